"""Views stacked for compiled code: one program for every view, not one per view.

The views of a fit differ only in their data (camera, fragments, targets), so compiled code
maps one view's computation over a leading view axis (`jax.vmap`) instead of repeating it per
view: tracing and compiling cost one view's work whatever their number. Views of different
sizes are padded to the largest: padded triangle slots have zero rows (A = 0, d = 0), padded
fragments zero weight and a pixel index past the image (dropped where images are composited),
padded vertices are lit and never read. The rows of each view are then cut back to its own
length, so the residual is the same vector, in the same order, as view by view.

    batches = stack(views)              # tuple of Batch, one per structure (lighting key, ...
    rows = each(batches, fn)            # fn(one ViewData) -> (rows,), cut and concatenated
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from .encoded import slot_rows


class Batch(eqx.Module):
    """ViewData of one structure stacked along a leading axis B; per view (static): its
    position in the list of views, its number of residual rows and of visible vertices."""

    views: object
    position: tuple = eqx.field(static=True)
    rows: tuple = eqx.field(static=True)
    vertices: tuple = eqx.field(static=True)


def view_rows(view) -> int:
    """The residual rows of one (unstacked) view: its triangle slots' (reduced: sel is None)
    or its counted fragments' three channels."""
    if view.sel is None:
        return len(view.corner) * slot_rows(view) * 3
    return len(view.sel) * 3


def _pad(leaves: list, fill) -> np.ndarray:
    """Arrays of one leaf across views, padded along axis 0 to the longest, stacked."""
    leaves = [np.asarray(x) for x in leaves]
    if leaves[0].ndim == 0 or len({x.shape for x in leaves}) == 1:
        return np.stack(leaves)
    n = max(x.shape[0] for x in leaves)
    out = np.full((len(leaves), n) + leaves[0].shape[1:], fill, leaves[0].dtype)
    for i, x in enumerate(leaves):
        out[i, :len(x)] = x
    return out


def _stack(views: list):
    """One ViewData whose leaves are the views' leaves padded and stacked."""
    first = views[0]
    pixels = first.geometry.frags.width * first.geometry.frags.height if \
        first.geometry.frags is not None else 0
    flat = [jax.tree_util.tree_flatten_with_path(v)[0] for v in views]
    _, tree = jax.tree_util.tree_flatten(first)
    leaves = []
    for parts in zip(*flat):
        name = jax.tree_util.keystr(parts[0][0])
        fill = pixels if name.endswith(".frags.pixel") else 0
        leaves.append(_pad([leaf for _, leaf in parts], fill))
    return jax.tree_util.tree_unflatten(tree, leaves)


def stack(views, sizes=view_rows) -> tuple[Batch, ...]:
    """The views grouped by structure (one program each: the lighting key, and the
    geometry's static parts, e.g. its material names, which differ between the files of a
    joint fit), each group stacked; sizes(view): its residual rows (what `each` cuts a view's
    output back to)."""
    groups: dict = {}
    for i, v in enumerate(views):
        groups.setdefault(jax.tree_util.tree_structure(v), []).append(i)
    return tuple(Batch(_stack([views[i] for i in g]), tuple(g),
                       tuple(sizes(views[i]) for i in g),
                       tuple(len(views[i].geometry.eye_positions) for i in g))
                 for g in groups.values())


def each(batches, fn, cut: str | None = "rows") -> list:
    """fn(one ViewData) mapped over every stacked view; per view, in the views' own order,
    its output cut back to its length: `cut` = "rows" (residual rows), "vertices" (visible
    vertices) or None (not cut)."""
    out = {}
    for batch in batches:
        result = jax.vmap(fn)(batch.views)
        sizes = getattr(batch, cut) if cut else (None,) * len(batch.rows)
        for b, (i, n) in enumerate(zip(batch.position, sizes)):
            out[i] = jax.tree_util.tree_map(lambda x, b=b, n=n: x[b] if n is None else x[b, :n],
                                            result)
    return [out[i] for i in sorted(out)]
