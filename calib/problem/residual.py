"""Image residuals of a fit: masks, weights, losses, and the exact per-triangle reduction.

Counted pixels are a view's mask (all pixels without one), each with weight w = the view's
weight. Pixels no triangle covers show the background whatever the lighting: they enter the
cost as a constant only.

Reduction. A Gouraud pixel p of triangle t is Σ_k β_pk c_tk over the triangle's
three clamped corner colors, so per channel

    Σ_p w_p (β_p·c − y_p)² = cᵀ G c − 2 cᵀ b + Σ w y²,   G = Σ w β βᵀ (3×3),  b = Σ w β y.

With G = Q Λ Qᵀ the rows r = Λ^½ Qᵀ c − Λ^-½ Qᵀ b (three per channel) have ‖r‖² equal to that
cost minus a constant, so the reduced residual has the same minimizer and the same JᵀJ as the
full one, at a length that does not grow with the image. A flat triangle reduces to one row per
channel, √W (c − ȳ). An sRGB framebuffer (GL_FRAMEBUFFER_SRGB: a pixel stores sRGB(β·c), no
linear function of the corner colors) is reduced per triangle at each point instead
(calib.problem.encoded: the same cost, JᵀJ and Jᵀr as its pixels' rows). What neither
reduction takes keeps the full residual: non-quadratic losses (ΔE00, robust), per-fragment
lighting ("phong": a pixel's color is no mix of vertex colors), and a linear target whose
exposure is fitted (its display values move with it). GL's clamp is no such case: it acts on
each vertex color before interpolation, so the corner colors c are clamped and the pixel stays
linear in them; the sRGB encoding acts after interpolation, per fragment.

    spec = Spec(params.groups, "rgb", reduce=True, dtype="float64")
    r = rows(spec, values, (views, base_state, prior))      # (rows,), traced or not
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from model.lighting import LightingKey
from model.render import ViewGeometry, shade, vertex_colors
from model.scene import resolve_lighting
from model.state import Lighting

from ..solve.programs import bucket, run_once
from .color import delta_e_2000_srgb_terms
from .batch import each
from .encoded import encoded_rows, pixel_arrays
from .params import Params, batch_lights, view_lights
from .targets import Target, to_display

LOSSES = ("rgb", "lab", "robust")


@dataclass(frozen=True)
class Spec:
    """The static part of a residual (hashable, with an exact repr: a compiled program's key):
    the free groups, the loss, whether rows are reduced, the dtype's name."""

    groups: tuple
    loss: str
    reduce: bool
    dtype: str


class ViewData(eqx.Module):
    """One view prepared for fitting; every array is computed once, before iterating. A pytree:
    its arrays are passed to the jitted solve as data, not baked in as constants.

    sel (Q,) indices of counted fragments; target (Q, 3) display values at the view's
    exposure; linear (Q, 3) the linear target where the exposure is fitted (rows then bring it
    to the display at the fitted exposure of `State.views[index]`), else None; sqrt_w (Q,);
    reduced: A (K, 3, 3) [row, corner], d (K, 3, 3) [row, channel], corner (K, 3) vertex ids,
    front (K,) bool — or for flat shading A (K, 1, 1) = √W, corner (K, 1) provoking vertex;
    const: the cost of counted pixels the reduced rows leave out (uncovered ones included);
    n_values: counted pixel channels (the number of observations). Where the framebuffer
    encodes (calib.problem.encoded), A (K, 0, R) and d (K, 0, 3) are empty and slot (Q,),
    beta (Q, R) name each counted fragment's slot and its weights on the slot's corners.

    `reduced()` leaves out the per-fragment arrays (the counted ones and the geometry's
    fragments), which the reduced rows do not read: the reduced solve receives only what
    scales with the visible mesh, and a mask that drops pixels changes none of its shapes."""

    geometry: ViewGeometry
    eye: np.ndarray
    center: np.ndarray
    key: LightingKey = eqx.field(static=True)
    sel: np.ndarray
    target: np.ndarray
    sqrt_w: np.ndarray
    A: np.ndarray
    d: np.ndarray
    corner: np.ndarray
    front: np.ndarray
    const: float
    n_values: int
    linear: np.ndarray | None = None
    weight: np.ndarray = 1.0
    index: np.ndarray = 0
    slot: np.ndarray | None = None
    beta: np.ndarray | None = None

    def reduced(self) -> "ViewData":
        pixels = ("target", "sqrt_w")
        if self.slot is None:
            out = eqx.tree_at(lambda v: (v.target, v.sqrt_w), self, (None, None),
                              is_leaf=lambda x: x is None)
        else:   # an encoding view keeps its pixels, padded (`_padded`)
            out = self._padded(pixels + ("slot", "beta"), len(self.slot))
        return eqx.tree_at(lambda v: (v.sel, v.linear, v.geometry.frags, v.geometry.flat_vertex),
                           out, (None,) * 4, is_leaf=lambda x: x is None)

    def padded_pixels(self) -> "ViewData":
        """The view with its counted fragments padded with fragments of weight 0 (fragment 0
        again: its rows are zero), for the per-pixel residual (`Problem.live_rows` says which
        rows of the residual are real)."""
        return self._padded(("sel", "target", "sqrt_w", "linear"), len(self.sel))

    def _padded(self, names: tuple, n: int) -> "ViewData":
        """The per-pixel arrays `names` (those not None; n pixels) padded with zeros (weight
        0) to `pixel_slots(n)`: views of other scenes and masks with a similar count share
        one program."""
        have = [k for k in names if getattr(self, k) is not None]
        return eqx.tree_at(lambda v: tuple(getattr(v, k) for k in have), self,
                           tuple(padded(pixel_slots(n), *(getattr(self, k) for k in have))))


def prepare_view(geometry: ViewGeometry, eye, center, key: LightingKey, target: Target,
                 exposure: float = 1.0, weight: float = 1.0, index: int = 0,
                 exposed: bool = False, slots: np.ndarray | None = None) -> ViewData:
    """Sufficient statistics of `target` over its counted pixels, for view `index` seen from
    `eye` looking at `center` (where the rig's lights go), its display values taken at
    `exposure`; `exposed`: the exposure is fitted (the linear values are kept). slots: the
    triangles to keep rows for (sorted ids, e.g. an earlier mask's), so that a mask that only
    drops pixels keeps the reduced residual's shape; a triangle left with no counted pixel gets
    zero rows."""
    frags = geometry.frags
    H, W = frags.height, frags.width
    counted = np.asarray(target.counted, bool)
    flat_counted = counted.reshape(-1)
    sel = np.flatnonzero(flat_counted[frags.pixel])
    shown = target.display(exposure)
    y = shown.reshape(-1, 3)[frags.pixel[sel]]
    linear = target.values.reshape(-1, 3)[frags.pixel[sel]] if exposed else None
    w = np.full(len(sel), float(weight))
    covered = np.zeros(H * W, bool)
    covered[frags.pixel] = True
    bg = np.asarray(geometry.background, np.float64)
    uncovered = flat_counted & ~covered
    const = weight * float(np.sum((shown.reshape(-1, 3)[uncovered] - bg) ** 2))
    tri = frags.tri[sel]
    if slots is None or not np.isin(tri, slots).all():
        slots = np.unique(tri)
    inv = np.searchsorted(slots, tri)
    K = len(slots)
    first = _first_index(frags.tri, slots)
    encoded = None     # (slot, beta) of the counted fragments where the framebuffer encodes
    if geometry.srgb and not geometry.phong:
        flat = geometry.flat_vertex is not None
        encoded = pixel_arrays(frags, sel, inv, flat)
        R = encoded[1].shape[1]
        A, d = np.zeros((K, 0, R)), np.zeros((K, 0, 3))
        corner = geometry.flat_vertex[first][:, None] if flat else frags.vertex[first]
    elif geometry.flat_vertex is not None:
        Wt = np.bincount(inv, w, K)
        ybar = np.stack([np.bincount(inv, w * y[:, c], K) for c in range(3)], 1) \
            / np.where(Wt > 0, Wt, 1.0)[:, None]
        A = np.sqrt(Wt)[:, None, None]
        d = (np.sqrt(Wt)[:, None] * ybar)[:, None, :]
        corner = geometry.flat_vertex[first][:, None]
    else:
        beta = frags.bary[sel]
        G = np.zeros((K, 3, 3))
        np.add.at(G, inv, w[:, None, None] * beta[:, :, None] * beta[:, None, :])
        b = np.zeros((K, 3, 3))
        np.add.at(b, inv, w[:, None, None] * beta[:, :, None] * y[:, None, :])
        lam, Q = np.linalg.eigh(G)
        keep = lam > 1e-12 * np.maximum(lam.max(axis=1, keepdims=True), 1e-300)
        root = np.where(keep, np.sqrt(np.where(keep, lam, 1.0)), 0.0)
        inv_root = np.where(keep, 1.0 / np.where(keep, root, 1.0), 0.0)
        A = root[:, :, None] * np.transpose(Q, (0, 2, 1))
        d = inv_root[:, :, None] * np.einsum("kji,kjc->kic", Q, b)
        corner = frags.vertex[first]
    if encoded is None:
        const += float(np.sum(w[:, None] * y ** 2) - np.sum(d ** 2))
    front = frags.front[slots]
    A, d, corner, front = padded(bucket(K, least=8, per_octave=4), A, d, corner, front)
    return ViewData(geometry, np.asarray(eye, np.float64), np.asarray(center, np.float64), key,
                    sel, y, np.sqrt(w), A, d, corner, front, np.float64(const),
                    np.int64(counted.sum() * 3), linear, np.float64(weight), np.int32(index),
                    *(encoded or (None, None)))


def pixel_slots(n: int) -> int:
    """How many pixels a view of n counted pixels is padded to (calib.solve.programs.bucket:
    steps of at most 19%)."""
    return bucket(n, least=64, per_octave=4)


def padded(size: int, *arrays: np.ndarray) -> list[np.ndarray]:
    """Arrays (K, ...) padded with zeros along their first axis to `size`. For the reduced
    arrays: A = 0, d = 0 (rows of zero), corner 0, front False (vertex 0, lit and never
    weighed); views of other scenes and masks with a similar number of triangles then get
    one shape, and so share programs (calib.solve.programs.bucket)."""
    return [np.concatenate([x, np.zeros((size - len(x),) + x.shape[1:], x.dtype)])
            for x in arrays]


def slots_alike(views) -> tuple:
    """The views with their reduced arrays padded (`padded`) to the most triangle slots of
    the views of their kind (Gouraud or flat): every view then has as many rows, so that the
    residual of scenes of similar size, stacked (calib.problem.batch), has one shape."""
    most: dict = {}
    for v in views:
        most[np.shape(v.A)[1:]] = max(most.get(np.shape(v.A)[1:], 0), len(v.A))
    return tuple(eqx.tree_at(lambda x: (x.A, x.d, x.corner, x.front), v,
                             tuple(padded(most[np.shape(v.A)[1:]], v.A, v.d, v.corner, v.front)))
                 for v in views)


def _first_index(tri: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Index of the first fragment of each triangle in `slots` (any of its fragments names
    the same vertices)."""
    order = np.argsort(tri, kind="stable")
    return order[np.searchsorted(tri[order], slots)]


def own_lighting(state, index: int, eye, center) -> Lighting:
    """The lighting of view `index` (an int) of `state` (calib.problem.State): the rig's lights
    placed for a camera at `eye` looking at `center`, then the [[lights]] with the view's own
    values (calib.problem.params.view_lights)."""
    lighting = state.lighting
    return resolve_lighting(Lighting(view_lights(state, index), lighting.materials,
                                     lighting.light_model), state.rig, eye, center)


def view_lighting(view, state) -> Lighting:
    """The lighting of `view` (a ViewData or any view with `index`, `key`, `eye` and `center`,
    traced in a batch of views of one key): the rig's lights placed for its camera, then the
    [[lights]] with the view's own values."""
    lighting = state.lighting
    return resolve_lighting(Lighting(batch_lights(state, view.index, view.key),
                                     lighting.materials, lighting.light_model),
                            state.rig, view.eye, view.center)


def predict(view: ViewData, state, dtype) -> jnp.ndarray:
    """(Q, 3) predicted values of the counted fragments, as the framebuffer stores them (sRGB-
    encoded with GL_FRAMEBUFFER_SRGB). Only those are interpolated (or lit, per fragment): a
    subsample (the start's shininess scan) costs its size, not the image's."""
    return shade(view.geometry, view_lighting(view, state), view.key, dtype, view.sel)


def shown(view: ViewData, state, dtype) -> jnp.ndarray:
    """(Q, 3) the target's display values of the counted fragments: at the fitted exposure
    where it is fitted, else as prepared."""
    if view.linear is None:
        return jnp.asarray(view.target, dtype)
    exposure = jnp.stack([v.exposure for v in state.views])[view.index]
    return to_display(jnp.asarray(view.linear, dtype), "linear", exposure.astype(dtype))


def reduced_rows(view: ViewData, state, dtype) -> jnp.ndarray:
    """The reduced residual of one view: (K·rows·3,), same minimizer and JᵀJ as the full
    (where the framebuffer encodes, the same cost, JᵀJ and Jᵀr at every point)."""
    front, back = vertex_colors(view.geometry, view_lighting(view, state), view.key, dtype)
    table, corner = front, jnp.asarray(view.corner)
    if back is not None:
        table = jnp.concatenate([front, back])
        corner = corner + front.shape[0] * ~jnp.asarray(view.front)[:, None]
    c = table[corner]
    if view.slot is not None:
        return encoded_rows(view, c, dtype).reshape(-1)
    r = jnp.einsum("kjc,kcn->kjn", jnp.asarray(view.A, dtype), c) - jnp.asarray(view.d, dtype)
    return r.reshape(-1)


def full_rows(view: ViewData, state, dtype, loss: str = "rgb", scale: float = 2.0 / 255) -> jnp.ndarray:
    """The per-pixel residual of one view under `loss`, three rows per pixel:
    rgb: √w (ĉ − y) per channel; lab: √w times the three terms whose squares sum to
    ΔE00(ĉ, y)² (smooth at ΔE00 = 0, where ΔE00 itself is not); robust: Huber with `scale`."""
    pred = predict(view, state, dtype)
    y = shown(view, state, dtype)
    sw = jnp.asarray(view.sqrt_w, dtype)
    if loss == "lab":
        return (sw[:, None] * delta_e_2000_srgb_terms(pred, y)).reshape(-1)
    r = sw[:, None] * (pred - y)
    if loss == "robust":
        a = jnp.abs(r)
        big = jnp.sign(r) * jnp.sqrt(scale * (2 * jnp.where(a > scale, a, scale) - scale))
        r = jnp.where(a <= scale, r, big)
    return r.reshape(-1)


@run_once
def rows(spec: Spec, values: jnp.ndarray, data) -> jnp.ndarray:
    """The residual vector at physical `values` (n,); data = (batches of views (batch.stack),
    base State, prior), the prior (mean (n,), √weights (n,)) or None. One view's rows are
    mapped over each batch; the vector is the views' rows in order, then the prior's."""
    batches, base, prior = data
    dtype = jnp.dtype(spec.dtype)
    state = Params(base, spec.groups).state(values)
    one = (lambda v: reduced_rows(v, state, dtype)) if spec.reduce else \
        (lambda v: full_rows(v, state, dtype, spec.loss))
    parts = each(batches, one)
    if prior is not None:
        mean, sw = prior
        parts.append(sw * (values - mean))
    return jnp.concatenate(parts)
