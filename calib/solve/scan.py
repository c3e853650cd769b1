"""The shininess scan as one compiled program: the grid of shininess values is a batch axis.

For every grid value s at once (`jax.vmap`), from the values v (n,):

    v[shininess of every scanned group] = s;  v[every material color] = 1e-3 (from_small)
    repeat `steps` times:                     (a dynamic count: the start takes 1, profiles 2)
        per scanned group i, its color columns c_i and rows R_i (its faces' unsaturated ones):
            v[c_i] = argmin over [0, 1]^k ‖J[R_i, c_i] x − (J[R_i, c_i] v[c_i] − r[R_i])‖
    cost_i = Σ r(v)² over group i's rows (clamped: the real cost)

i.e. a bounded Gauss–Newton step on each group's colors with the shininess held, solved
exactly on its normal equations J_iᵀW_iJ_i (calib.solve.bounded; a group's colors fall into
independent blocks by channel: a material's red colors read only red rows). Nothing goes back
to the host between grid values or steps, and the start scan and the profiles run the same
program (the grid has the same length for both): it is compiled once per fit's shapes.

The rows are per-pixel rows of a subsample (calib.solve.start), but the program never forms
them where the pixel is a mix of vertex colors (Gouraud or flat). With C (K, R, 3) the clamped
corner colors of the sample's K triangles (R = 3 corners, 1 for flat) and β_p a pixel's
barycentrics, every sum over a triangle's pixels is one over its statistics, per channel c:

    G_tc = Σ_p u_pc w_p β_p β_pᵀ,  b_tc = Σ_p u_pc w_p y_pc β_p     (u: the channel is fitted)
    J_iᵀW_iJ_i = Σ_t,c D_tcᵀ G_tc D_tc,   J_iᵀW_i r = Σ_t,c D_tcᵀ (G_tc C_tc − b_tc)
    cost_i = Σ_t,c C_tcᵀ G⁰_t C_tc − 2 C_tcᵀ b⁰_tc + Σ_p w_p |y_p|²  (G⁰, b⁰: every channel)

with D = ∂C/∂v_c by forward mode at the visible vertices (columns of different materials share
a tangent: a vertex reads its own material's): the same numbers as the rows' (calib.problem.
residual's reduction, with a channel mask), at the cost of the mesh instead of the pixels.
Where the framebuffer encodes (a pixel stores V(β·C), V the sRGB curve), the statistics are
taken at each pass from the sample's pixels, values only (calib.problem.encoded): with
s_p = √w_p V'(β_p·C) and r_p = √w_p (V(β_p·C) − y_p), G_tc = Σ_p u_pc s_pc² β_p β_pᵀ, the
gradient's Σ_p u_pc s_pc r_pc β_p and the cost Σ_p |r_p|². Per-fragment lighting ("phong")
has no such statistics and keeps the rows.

    costs, values = run_scan(problem, plan, grid, values, steps, from_small)
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from model.lighting import LightingKey
from model.render import vertex_colors

from ..problem.batch import each, stack
from ..problem.encoded import statistics
from ..problem.params import Params
from ..problem.residual import padded, pixel_slots, view_lighting
from ..problem.residual import rows as plain_rows
from .bounded import bounded_lstsq
from .jacobian import columns
from .rows import Config, config, structure_of
from .programs import compiled


@dataclass(frozen=True)
class ScanPlan:
    """The static part of a scan (hashable, exact repr): the residual's Config; per scanned
    group its shininess components, its color components and their blocks (positions in its
    color components, one block per channel); every material color's components; `reduced`:
    by triangle statistics (else per-pixel rows)."""

    config: Config
    shininess: tuple
    colors: tuple
    blocks: tuple
    all_colors: tuple
    reduced: bool
    channels: tuple = ()   # per scanned group, per block: the color channel its rows read


def plan_of(problem, scanned, all_colors) -> ScanPlan:
    """The ScanPlan of the sampled per-pixel `problem` for `scanned`, per group (shininess
    components, color components), and `all_colors` (component arrays)."""
    channel = np.concatenate([np.arange(g.size) for g in problem.params.groups])
    as_tuple = lambda c: tuple(int(j) for j in c)
    channels = tuple(as_tuple(np.unique(channel[np.asarray(c, int)])) for _, c in scanned)
    blocks = tuple(tuple(as_tuple(np.flatnonzero(channel[np.asarray(c, int)] == ch)) for ch in chs)
                   for (_, c), chs in zip(scanned, channels))
    return ScanPlan(config(problem), tuple(as_tuple(s) for s, _ in scanned),
                    tuple(as_tuple(c) for _, c in scanned), blocks,
                    as_tuple(np.concatenate([np.asarray(c, int) for c in all_colors] or [[]])),
                    not problem.views[0].geometry.phong, channels)


class ScanView(eqx.Module):
    """One view's sample reduced per triangle (the module's statistics): its geometry (no
    fragments), eye, center and key; corner (K, R) vertex ids, front (K,), G (K, 3, R, R),
    b (K, 3, R), G0 (K, R, R), b0 (K, 3, R), member (K, P) 1 where the triangle is one of
    scanned group p's faces; index: the view's among the scene's (its own light values).
    Where the framebuffer encodes, G, b, G0, b0 are None and the sample's pixels are kept:
    slot (Q,) their triangle, beta (Q, R), target (Q, 3), sqrt_w (Q,), usable (Q, 3)."""

    geometry: object
    eye: np.ndarray
    center: np.ndarray
    key: LightingKey = eqx.field(static=True)
    corner: np.ndarray
    front: np.ndarray
    G: np.ndarray
    b: np.ndarray
    G0: np.ndarray
    b0: np.ndarray
    member: np.ndarray
    index: np.ndarray = 0
    slot: np.ndarray | None = None
    beta: np.ndarray | None = None
    target: np.ndarray | None = None
    sqrt_w: np.ndarray | None = None
    usable: np.ndarray | None = None


def reduce_sample(view, shown: np.ndarray, usable: np.ndarray, member) -> tuple:
    """(ScanView, Σ w|y|² per group (P,)) of a sampled per-pixel ViewData: shown (Q, 3) its
    display values, usable (Q, 3) the channels fitted, member(view, codes (K,)) -> (K, P)
    bool."""
    frags, sel = view.geometry.frags, np.asarray(view.sel)
    tri = np.asarray(frags.tri)[sel]
    slots, first, inv = np.unique(tri, return_index=True, return_inverse=True)
    K = len(slots)
    w = np.asarray(view.sqrt_w, np.float64) ** 2
    flat = view.geometry.flat_vertex
    if flat is not None:
        beta, corner = np.ones((len(sel), 1)), np.asarray(flat)[sel][first][:, None]
    else:
        beta, corner = np.asarray(frags.bary)[sel], np.asarray(frags.vertex)[sel][first]
    code = np.zeros(K, int)
    code[inv] = face_codes(view, sel)
    member = member(view, code)
    # padded to the view's visible triangles (zero statistics): the shapes, and so the
    # program, do not change with the sample or the mask (the profiles after an outlier refit)
    visible = max(len(np.unique(np.asarray(frags.tri))), K)
    pixels = {}
    if view.geometry.srgb:      # statistics taken at each pass (_triangle_terms)
        G = b = G0 = b0 = None
        yy = np.zeros(member.shape[1])
        pixels = dict(zip(("slot", "beta", "target", "sqrt_w", "usable"), padded(
            pixel_slots(len(sel)), inv.astype(np.int32), beta,
            np.asarray(shown, np.float64), np.sqrt(w), np.asarray(usable, bool))))
    else:
        outer = beta[:, :, None] * beta[:, None, :]
        uw = usable * w[:, None]
        total = lambda x: _segment_sum(inv, K, x)
        G = total(uw[:, :, None, None] * outer[:, None])
        b = total((uw * shown)[:, :, None] * beta[:, None, :])
        G0 = total(w[:, None, None] * outer)
        b0 = total((w[:, None] * shown)[:, :, None] * beta[:, None, :])
        yy = (w * np.sum(shown ** 2, axis=1)) @ member[inv]
        G, b, G0, b0 = padded(visible, G, b, G0, b0)
    geometry = eqx.tree_at(lambda g: (g.frags, g.flat_vertex), view.geometry, (None, None),
                           is_leaf=lambda x: x is None)
    corner, front, member = padded(visible, corner.astype(np.int32),
                                   np.asarray(frags.front)[slots], member.astype(np.float64))
    return ScanView(geometry, view.eye, view.center, view.key, corner, front, G, b, G0, b0,
                    member, view.index, **pixels), yy


def _segment_sum(ids: np.ndarray, k: int, x: np.ndarray) -> np.ndarray:
    """(k, ...) the sums of x (Q, ...) over rows with the same id (ids (Q,) in [0, k))."""
    flat = x.reshape(len(x), -1)
    return np.stack([np.bincount(ids, flat[:, f], k) for f in range(flat.shape[1])],
                    axis=1).reshape((k,) + x.shape[1:])


def face_codes(view, sel) -> np.ndarray:
    """(Q,) the face of each counted fragment `sel`: 2·material + 1 for a back face lit with
    the back side (two-sided lighting), else 2·material."""
    frags = view.geometry.frags
    mat = np.asarray(view.geometry.material)[np.asarray(frags.vertex)[sel, 0]]
    back = ~np.asarray(frags.front)[np.asarray(frags.tri)[sel]] & view.key.two_side
    return 2 * mat + back


def _corner_colors(view: ScanView, state, dtype):
    """(K, R, 3) the clamped corner colors of the view's triangles."""
    front, back = vertex_colors(view.geometry, view_lighting(view, state), view.key, dtype)
    table, corner = front, jnp.asarray(view.corner)
    if back is not None:
        table = jnp.concatenate([front, back])
        corner = corner + front.shape[0] * ~jnp.asarray(view.front)[:, None]
    return table[corner].astype(jnp.float64)


def _reduced_terms(plan, data, v):
    """(per scanned group (J_iᵀW_iJ_i (k, k), J_iᵀW_i r (k,)), the groups' costs (P,)) at v,
    from the triangle statistics: one forward-mode pass over the visible vertices."""
    batches, base, yy = data
    dtype = jnp.dtype(plan.config.spec.dtype)
    needed = sorted({j for c in plan.colors for j in c})
    touch = [plan.config.touch[j] for j in needed]
    shared = _tangents(touch)
    seeds = np.zeros((max(shared, default=-1) + 1, len(v)))
    seeds[shared, needed] = 1.0
    at = {j: k for k, j in enumerate(needed)}
    params = Params(base, plan.config.spec.groups)

    def one_view(view):
        color = lambda u: _corner_colors(view, params.state(u.astype(dtype)), dtype)
        C, Ds = jax.vmap(lambda s: jax.jvp(color, (v,), (s,)), out_axes=(None, -1))(
            jnp.asarray(seeds))
        # a corner reads the columns of its triangle's material only
        names = view.geometry.material_names
        by_material = np.array([[t is None or n in t for t in touch] for n in names],
                               np.float64)
        material = jnp.asarray(view.geometry.material)[jnp.asarray(view.corner)[:, 0]]
        reads = jnp.asarray(by_material)[material]                        # (K, columns)
        # a column moves only its own channel's rows (module: `blocks`), so each block's
        # normal equations are formed from that channel alone: H has no entry between blocks
        G, resid, quad = _triangle_terms(view, C)
        out = []
        for i, cols in enumerate(plan.colors):
            m = view.member[:, i]
            H = jnp.zeros((len(cols), len(cols)), Ds.dtype)
            q = jnp.zeros(len(cols), Ds.dtype)
            for block, ch in zip(plan.blocks[i], plan.channels[i]):
                idx = np.asarray([at[cols[b]] for b in block], int)
                Dc = Ds[:, :, ch][..., np.asarray(shared, int)[idx]] * reads[:, None, idx]
                GDc = jnp.sum(G[:, ch, :, :, None] * Dc[:, None], axis=2)  # (K, R, b)
                mD = (m[:, None, None] * Dc).reshape(-1, len(block))
                ix = np.asarray(block, int)
                H = H.at[np.ix_(ix, ix)].set(mD.T @ GDc.reshape(mD.shape))
                q = q.at[ix].set(mD.T @ resid[:, :, ch].reshape(-1))
            out.append((H, q))
        return out, quad @ view.member

    terms, costs = _summed(each(batches, one_view, cut=None))
    return terms, costs + yy


def _triangle_terms(view: ScanView, C) -> tuple:
    """(G (K, 3, R, R), the gradient's per-corner sums (K, R, 3), the cost per triangle (K,),
    less Σ w|y|² where the statistics are fixed) of a view at corner colors C (K, R, 3)."""
    if view.slot is None:
        resid = jnp.sum(jnp.moveaxis(view.G, 1, -1) * C[:, None], axis=2) \
            - jnp.swapaxes(view.b, 1, 2)
        quad = jnp.einsum("krc,krs,ksc->k", C, view.G0, C) - 2 * jnp.einsum(
            "krc,kcr->k", C, view.b0)
        return view.G, resid, quad
    G, g, rr = statistics(view, C, C.dtype, view.usable)
    return G, jnp.swapaxes(g, 1, 2), jnp.sum(rr, axis=1)


def _tangents(touch: list) -> list:
    """Per column (its materials, None: all), a tangent it shares with columns of other
    materials only (greedy): a vertex is lit with its own material's values, so one tangent
    carries each material's own column (45 colors of five materials: 9 tangents)."""
    meet = lambda a, b: a is None or b is None or bool(set(a) & set(b))
    out: list = []
    for j, t in enumerate(touch):
        taken = {out[k] for k in range(j) if meet(touch[k], t)}
        out.append(next(c for c in range(len(touch)) if c not in taken))
    return out


def _summed(per_view: list):
    return jax.tree_util.tree_map(lambda *xs: sum(xs), *per_view)


def _pixel_terms(plan, data, v):
    """As `_reduced_terms`, from the per-pixel rows (any shading)."""
    rows_data, weights, costs_of = data
    fn, colors, reads = _pixel_setup(plan, rows_data, len(v))
    r, js = columns(fn, colors, v)
    out = []
    for i, cols in enumerate(plan.colors):
        A = js[:, np.asarray(colors)[np.asarray(cols, int)]] * reads[i]    # (rows, k)
        Aw = A * weights[i][:, None]
        out.append((Aw.T @ A, Aw.T @ r))
    return out, costs_of @ (r * r)


def _pixel_setup(plan, rows_data, n):
    """The rows as a function of v (float64), the column groups, and per scanned group
    (rows, k) where its rows read its columns (a row shares a tangent with values it does
    not read)."""
    cfg = plan.config
    dtype = jnp.dtype(cfg.spec.dtype)
    fn = lambda u: plain_rows(cfg.spec, u.astype(dtype), rows_data).astype(jnp.float64)
    if cfg.colors is None:
        return fn, tuple(range(n)), [1.0] * len(plan.colors)
    units, P = structure_of(cfg, rows_data)
    by_row = jnp.asarray(np.asarray(P).any(axis=1), jnp.float64)[units.row_classes()]
    return fn, cfg.colors, [by_row[:, np.asarray(c, int)] for c in plan.colors]


def scan_program(plan: ScanPlan, grid, values, data, steps, from_small):
    """(costs (G, P), values (G, n)) over `grid` (G,): see the module. data: (batches of
    ScanView, base State, Σ w|y|² (P,)) reduced, or (the sample's per-pixel data, weights
    (P, rows) of the rows each group's colors are fitted to, costs_of (P, rows) the rows each
    group's cost sums); steps: Gauss–Newton steps (int32 scalar); from_small: bool scalar.
    The loop runs steps + 1 passes and keeps the last one's cost, not its step: the lighting
    is traced once, for the pass that gives both."""
    terms = _reduced_terms if plan.reduced else _pixel_terms
    fitted = _fitted(plan, data)

    def step(k, carry):
        v, _ = carry
        normal, cost = terms(plan, data, v)
        new = v
        for i, ((H, q), cols, blocks) in enumerate(zip(normal, plan.colors, plan.blocks)):
            if not cols:
                continue
            c = np.asarray(cols, int)
            x = bounded_lstsq(H, H @ new[c] - q, blocks)
            # nothing to fit the colors to: they keep their values
            new = new.at[c].set(jnp.where(fitted[i], x, values[c]))
        return jnp.where(k < steps, new, v), cost

    def one(s):
        v = values
        for cols in plan.shininess:
            v = v.at[np.asarray(cols, int)].set(s)
        if plan.all_colors:
            small = v.at[np.asarray(plan.all_colors, int)].set(1e-3)  # nothing clamps there
            v = jnp.where(from_small, small, v)
        v, cost = jax.lax.fori_loop(0, steps + 1, step,
                                    (v, jnp.zeros(len(plan.colors), jnp.float64)))
        return cost, v

    return jax.vmap(one)(grid)


def _fitted(plan, data) -> list:
    """Per scanned group, whether any of its rows is fitted (a traced bool)."""
    if plan.reduced:
        def weighed(view):      # (P,) the weight each group's triangles carry
            w = (jnp.sum(jnp.abs(view.G), (1, 2, 3)) if view.slot is None else
                 jax.ops.segment_sum(jnp.sum(view.usable, 1) * view.sqrt_w, view.slot,
                                     len(view.corner)))
            return w @ view.member
        total = _summed(each(data[0], weighed, cut=None))
        return [total[i] > 0 for i in range(len(plan.colors))]
    return [jnp.any(data[1][i] > 0) for i in range(len(plan.colors))]


def scan_data(problem, plan: ScanPlan, shown, usable, member):
    """The data `scan_program` reads for the sampled `problem`: shown, usable per view (Q, 3)
    display values and fitted channels; member(view, codes (Q,)) -> (Q, P) bool."""
    if not plan.reduced:
        mine = np.concatenate([member(v, face_codes(v, np.asarray(v.sel))) for v in
                               problem.views]).T.repeat(3, axis=1)
        fit = mine & np.concatenate([u.reshape(-1) for u in usable])
        live = problem.live_rows              # the data's rows: padding weighs nothing
        weights = np.zeros((2, len(mine), len(live)))
        weights[:, :, live] = fit, mine
        return (problem.data, jnp.asarray(weights[0]), jnp.asarray(weights[1]))
    views, yy = zip(*(reduce_sample(v, y, u, member)
                      for v, y, u in zip(problem.views, shown, usable)))
    batches = stack(views, sizes=lambda v: 0)
    return (jax.device_put(batches), problem.params.base, jnp.asarray(sum(yy), jnp.float64))


def run_scan(plan: ScanPlan, data, grid, values, steps: int,
             from_small: bool) -> tuple[np.ndarray, np.ndarray]:
    """`scan_program` compiled for `data`'s shapes (one program for any grid values, step
    count and start), run; (costs (G, P), values (G, n)) on the host."""
    args = (jnp.asarray(grid, jnp.float64), jnp.asarray(values, jnp.float64), data,
            jnp.asarray(steps, jnp.int32), jnp.asarray(from_small))
    costs, found = compiled(scan_program, plan, *args)(*args)
    return np.asarray(costs), np.asarray(found)
