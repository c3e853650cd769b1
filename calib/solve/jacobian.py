"""The residual's Jacobian by groups of columns that share no row (Curtis, Powell & Reid 1974).

A material's constants move only the rows of triangles drawn with it: masonry's diffuse red
and wood's never meet in one row. Columns that share no row can share one forward-mode
tangent: its JVP is their sum, and each row's entry in it belongs to the one column of the
group that touches that row. On the thesis frame the 50 material values (five materials'
ambient, diffuse, specular and shininess) need 10 tangents instead of 50. The numbers are those
of plain forward mode (the same sums, not an approximation). Values that every row reads
(lights, the light model, the rig) get a tangent of their own; where no two columns can share
one, the residual keeps plain autodiff.

The same structure makes LM's normal equations cheap. Rows of one class (the material set
they read) see at most one value per group, so with the grouped columns J_S = J S (rows × g)

    JᵀJ = Σ_k P_kᵀ (J_S,kᵀ J_S,k) P_k,   P_k (g × n): group c -> its value that class k reads,

which costs rows·g² instead of rows·n²: the linear algebra of a step no longer grows with the
mesh as the Jacobian's n columns would make it (calib.solve.descent).

    colors, classes = coloring(touches(params), views, reduce)   # host, once
    f = grouped(fn, colors, structure)          # fn with a JVP that uses them (linearize, grad)
    r, J = expand(fn, colors, structure, v)     # fn(v) and its (rows, n) Jacobian, by a gather
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..problem.encoded import slot_rows


def touches(params) -> tuple:
    """Per value (n,): the (sorted) material names whose rows it can move, or None (every
    row). Tuples, not sets: the repr is part of a compiled program's cache key."""
    out = []
    for g in params.groups:
        names = None
        if all(p.kind == "material" for p in g.paths):
            names = tuple(sorted({p.owner for p in g.paths}))
        out += [names] * g.size
    return tuple(out)


def rows_per_unit(view, reduce: bool) -> int:
    """Residual rows per unit: a triangle slot's 3·rows (reduced), a fragment's 3 channels."""
    return slot_rows(view) * 3 if reduce else 3


def unit_materials(view, reduce: bool, xp=np):
    """(units, corners) material ids (into `view.geometry.material_names`) of the vertices each
    unit of rows reads, and the rows per unit: a triangle slot's 3·rows (reduced) or a counted
    fragment's 3 channels (full; flat shading reads the provoking vertex only)."""
    material = xp.asarray(view.geometry.material)
    if reduce:
        return material[xp.asarray(view.corner)], rows_per_unit(view, True)
    sel = xp.asarray(view.sel)
    flat = view.geometry.flat_vertex
    vertex = (xp.asarray(flat)[sel][:, None] if flat is not None
              else xp.asarray(view.geometry.frags.vertex)[sel])
    return material[vertex], 3


def _reads(touch: tuple, names) -> np.ndarray:
    """(n, len(names)) whether value j moves the rows of material names[m]."""
    return np.array([[t is None or m in t for m in names] for t in touch], bool).reshape(
        len(touch), len(names))


def coloring(touch: tuple, views, reduce: bool) -> tuple[tuple | None, tuple]:
    """(colors, classes): a group per value such that no residual row reads two values of one
    group (greedy, in value order), or None when that needs as many groups as values; and the
    row classes, the distinct sorted material-name sets that rows read. Prior rows read one
    value each and bind nothing."""
    n = len(touch)
    classes = set()
    for view in views:
        ids, _ = unit_materials(view, reduce)
        names = view.geometry.material_names
        classes |= {tuple(sorted({names[m] for m in combo}))
                    for combo in np.unique(np.asarray(ids), axis=0)}
    classes = tuple(sorted(classes))
    conflict = np.eye(n, dtype=bool)
    for cls in classes:
        reads = _reads(touch, cls).any(axis=1)
        conflict |= reads[:, None] & reads[None, :]
    colors = np.full(n, -1)
    for j in range(n):
        taken = set(colors[conflict[j] & (colors >= 0)])
        colors[j] = next(c for c in range(n) if c not in taken)
    return (None if colors.max() + 1 >= n else tuple(int(c) for c in colors)), classes


def selection(touch: tuple, colors: tuple, classes: tuple, n_prior: int) -> np.ndarray:
    """(classes + n_prior, groups, n) P: P[k, c, j] = 1 where value j is group c's value that
    rows of class k read (prior row j is a class of its own, reading value j)."""
    colors = np.asarray(colors)
    n, g = len(colors), colors.max() + 1
    P = np.zeros((len(classes) + n_prior, g, n))
    for k, cls in enumerate(classes):
        j = np.flatnonzero(_reads(touch, cls).any(axis=1))
        P[k, colors[j], j] = 1.0
    j = np.arange(n_prior)
    P[len(classes) + j, colors[j], j] = 1.0
    return P


class Units(eqx.Module):
    """The residual's rows as units that read one material set each, in the residual's order:
    per view its triangle slots (reduced) or counted fragments (full), then the prior's rows.
    classes: per segment, (units,) the class of each unit; per: its rows per unit (static)."""

    classes: tuple
    per: tuple = eqx.field(static=True)

    def blocks(self, x: jax.Array):
        """Per segment, (units, per, ...) of the rows-first array x, with its units' classes."""
        start = 0
        for cls, per in zip(self.classes, self.per):
            n = cls.shape[0] * per
            yield x[start:start + n].reshape(cls.shape[0], per, *x.shape[1:]), cls
            start += n

    def row_classes(self) -> jax.Array:
        """(rows,) the class of every row."""
        return jnp.concatenate([jnp.repeat(cls, per) for cls, per in zip(self.classes, self.per)])


def units(classes: tuple, batches, reduce: bool, n_prior: int) -> Units:
    """The residual's `Units` (a pytree: its class arrays are computed from data in the
    program) for the views stacked in `batches` (calib.problem.batch), in the views' order;
    prior row j is a unit of class len(classes) + j."""
    found = {}
    for batch in batches:
        names = batch.views.geometry.material_names
        table = np.array([[m in cls for m in names] for cls in classes], bool)  # (K, M)

        def unit_classes(view):
            ids, _ = unit_materials(view, reduce, jnp)
            sets = (ids[:, :, None] == jnp.arange(len(names))).any(axis=1)  # (units, M)
            return jnp.argmax((sets[:, None, :] == table[None]).all(axis=-1), axis=1)

        stacked = jax.vmap(unit_classes)(batch.views)
        p = rows_per_unit(batch.views, reduce)
        for b, (i, n) in enumerate(zip(batch.position, batch.rows)):
            found[i] = (stacked[b, :n // p], p)
    parts = [found[i][0] for i in sorted(found)]
    per = [found[i][1] for i in sorted(found)]
    if n_prior:
        parts.append(len(classes) + jnp.arange(n_prior))
        per.append(1)
    return Units(tuple(parts), tuple(per))


def seeds(colors: tuple) -> np.ndarray:
    """(groups, n) the tangent of each group: 1 at its values."""
    colors = np.asarray(colors)
    return np.eye(colors.max() + 1)[colors].T


def columns(fn, colors: tuple, v: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(fn(v) (rows,), J_S (rows, g)): the grouped columns, one forward-mode tangent each."""
    return jax.vmap(lambda s: jax.jvp(fn, (v,), (s,)), out_axes=(None, 1))(
        jnp.asarray(seeds(colors), v.dtype))


def grouped(fn, colors: tuple, structure):
    """`fn` (n,) -> (rows,) with a JVP rule that takes one tangent per group and applies the
    grouped columns J_S (rows × g) directly: row i's entry of J dv is Σ_c J_S[i, c] dv[j_c],
    j_c the value of group c that the row's class reads (P), so neither the (rows × n)
    Jacobian nor a dependence mask is ever formed. `jax.linearize` (optimistix) and `jax.grad`
    (by transposing J dv) go through it; the whole Jacobian is `expand`'s.
    structure() -> (`Units`, P (classes, g, n) of `selection`)."""

    @jax.custom_jvp
    def f(v):
        return fn(v)

    @f.defjvp
    def f_jvp(primals, tangents):
        (v,), (dv,) = primals, tangents
        r, js = columns(fn, colors, v)
        unit, P = structure()
        # (a float32 residual of float64 values: the tangent in the residual's dtype)
        per_class = jnp.einsum("kcj,j->kc", jnp.asarray(P, js.dtype), dv.astype(js.dtype))
        # (sums of products, not einsum: XLA's CPU batched matmul is slow at these sizes)
        return r, jnp.concatenate([jnp.sum(b * per_class[cls][:, None, :], axis=-1).reshape(-1)
                                   for b, cls in unit.blocks(js)])

    return f


def expand(fn, colors: tuple, structure, v: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(fn(v) (rows,), J (rows, n)): the whole Jacobian of `fn` at v from its grouped columns:
    J[i, j] is J_S[i, c_j] where row i's class reads value j, else 0 (a gather, rows·n work;
    `jax.jacfwd` through `grouped` would take rows·g·n)."""
    r, js = columns(fn, colors, v)
    js = js[:, np.asarray(colors)]
    unit, P = structure()
    reads = jnp.asarray(np.asarray(P).any(axis=1), js.dtype)  # (classes, n)
    return r, jnp.concatenate([(b * reads[cls][:, None, :]).reshape(-1, js.shape[1])
                               for b, cls in unit.blocks(js)])
