"""Rasterization: visibility once per view (numpy), then differentiable interpolation (JAX).

`rasterize` finds, for every pixel center, the nearest triangle (depth test GL_LESS, earlier
triangle wins ties, as in draw order) with llvmpipe's rules: window coordinates snapped to
1/256 pixel, edge functions in exact integers, a tie rule for pixel centers on an edge. Each
triangle's pixel rows are solved for their exact span (the edge functions are linear along a
row), so the work is proportional to the fragments drawn; depth comes from the triangle's
plane in window space and is resolved in one z-buffer pass of (24-bit depth, triangle) keys.
Triangles crossing the near plane (or far outside the viewport) are clipped in clip space.
Visibility is discrete and independent of lighting, so it is computed once and cached.

Barycentrics are perspective-correct and come from one formula, the 2D-homogeneous inverse
(Olano & Greer 1997): with the columns c_k = (x_k, y_k, w_k) of a triangle's clip coordinates
and a pixel center (u, v) in NDC,  b_k ∝ (c_{k+1} × c_{k+2}) · (u, v, 1),  Σ b_k = 1.
`barycentrics` evaluates it in JAX, so images are differentiable in vertex positions.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

SUBPIXEL = 256            # llvmpipe snaps window coordinates to 1/256 pixel
GUARD = 1 << 18           # window coordinates kept within ±GUARD pixels (exact int64 edges)
FRAGMENT_BUDGET = 1 << 22  # fragments per vectorized batch
DEPTH_MAX = (1 << 24) - 1  # a 24-bit depth buffer, as OSMesa gives: depths compare quantized


class Fragments(eqx.Module):
    """The visible fragments of one view.

    pixel (P,) int64 flat index into an (height, width) image, row 0 at the TOP; tri (P,) int32
    triangle; vertex (P, 3) int32 its corners' vertex ids; bary (P, 3) float64 perspective-correct
    barycentrics; ndc (P, 2) float64 pixel centers in NDC; front (T,) bool facing of each
    triangle (counter-clockwise in window space = front)."""

    width: int = eqx.field(static=True)
    height: int = eqx.field(static=True)
    pixel: np.ndarray
    tri: np.ndarray
    vertex: np.ndarray
    bary: np.ndarray
    ndc: np.ndarray
    front: np.ndarray

    @property
    def pixel_front(self) -> np.ndarray:
        """(P,) bool: the pixel's triangle faces the viewer."""
        return self.front[self.tri]

    def coverage(self) -> np.ndarray:
        """(height, width) bool: pixels covered by some triangle."""
        m = np.zeros(self.width * self.height, bool)
        m[np.asarray(self.pixel)] = True
        return m.reshape(self.height, self.width)


def clip_coordinates(projection: np.ndarray, modelview: np.ndarray,
                     positions: np.ndarray) -> np.ndarray:
    """(V, 3) object coordinates -> (V, 4) clip coordinates, float64."""
    p = np.concatenate([positions, np.ones((len(positions), 1))], axis=1)
    return p @ (projection @ modelview).T


def _homogeneous_bary(xp, ctri, uv):
    """Normalized perspective-correct barycentrics. ctri (..., 3, 4) clip coords, uv (..., 2)."""
    cols = ctri[..., [0, 1, 3]]                     # (..., 3, 3): c_k = (x, y, w)
    p = xp.concatenate([uv, xp.ones_like(uv[..., :1])], axis=-1)
    rows = xp.stack([xp.cross(cols[..., 1, :], cols[..., 2, :]),
                     xp.cross(cols[..., 2, :], cols[..., 0, :]),
                     xp.cross(cols[..., 0, :], cols[..., 1, :])], axis=-2)
    b = xp.sum(rows * p[..., None, :], axis=-1)
    s = xp.sum(b, axis=-1, keepdims=True)
    return b / xp.where(s == 0, 1.0, s)


def barycentrics(clip: jax.Array, frags: Fragments) -> jax.Array:
    """Differentiable (P, 3) barycentrics of the cached fragments for vertex clip coords (V, 4)."""
    return _homogeneous_bary(jnp, clip[jnp.asarray(frags.vertex)], jnp.asarray(frags.ndc, clip.dtype))


# ------------------------------------------------------------------------------- clipping
def _planes(width: int, height: int) -> np.ndarray:
    """Clip planes p (p · v >= 0 inside): near, then a guard band of ±GUARD pixels."""
    gx, gy = 2.0 * GUARD / width, 2.0 * GUARD / height
    return np.array([[0, 0, 1, 1], [-1, 0, 0, gx], [1, 0, 0, gx], [0, -1, 0, gy], [0, 1, 0, gy]],
                    dtype=np.float64)


def _clip_triangle(ctri: np.ndarray, planes: np.ndarray) -> list[np.ndarray]:
    """Sutherland–Hodgman on one triangle (3, 4): the clipped polygon as a fan of (3, 4)."""
    poly = list(ctri)
    for plane in planes:
        out = []
        for i, a in enumerate(poly):
            b = poly[(i + 1) % len(poly)]
            da, db = a @ plane, b @ plane
            if da >= 0:
                out.append(a)
            if (da >= 0) != (db >= 0):
                out.append(a + (b - a) * (da / (da - db)))
        poly = out
        if len(poly) < 3:
            return []
    return [np.stack([poly[0], poly[i], poly[i + 1]]) for i in range(1, len(poly) - 1)]


def _raster_triangles(clip: np.ndarray, triangles: np.ndarray, width: int, height: int):
    """Sub-triangles to scan: (K, 3, 4) clip coords and (K,) source triangle ids."""
    ctri = clip[triangles]                                  # (T, 3, 4)
    planes = _planes(width, height)
    dist = ctri @ planes.T                                  # (T, 3, planes)
    inside = np.all(dist >= 0, axis=(1, 2)) & np.all(ctri[..., 3] > 0, axis=1)
    rejected = np.any(np.all(dist < 0, axis=1), axis=1)
    parts, ids = [ctri[inside]], [np.flatnonzero(inside)]
    for t in np.flatnonzero(~inside & ~rejected):
        sub = _clip_triangle(ctri[t], planes)
        if sub:
            parts.append(np.stack(sub))
            ids.append(np.full(len(sub), t))
    return np.concatenate(parts), np.concatenate(ids).astype(np.int64)


# ---------------------------------------------------------------------------- rasterization
def _edge_bias(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(K, 3) int64: 0 where an edge (vertex k -> k+1 of a counter-clockwise triangle) owns the
    pixel centers exactly on it, 1 where it does not. GL window coordinates are y-up; llvmpipe
    draws OSMesa buffers y-flipped with a top-left rule, which here is the bottom-left rule:
    an edge owns its centers when it is a left edge (dy < 0) or a bottom edge (dy == 0, dx > 0)."""
    dx = np.roll(x, -1, axis=1) - x
    dy = np.roll(y, -1, axis=1) - y
    owns = (dy < 0) | ((dy == 0) & (dx > 0))
    return np.where(owns, 0, 1).astype(np.int64)


def _depth_plane(win: np.ndarray) -> np.ndarray:
    """(K, 3) (a, b, c) with z_ndc = a x_ndc + b y_ndc + c over each triangle (K, 3, 3) of NDC
    vertices: depth is affine in window space. A triangle degenerate in floating point (its
    snapped area can still be non-zero) gets its mean depth."""
    e1, e2 = win[:, 1] - win[:, 0], win[:, 2] - win[:, 0]
    det = e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]
    ok = det != 0
    d = np.where(ok, det, 1.0)
    a = np.where(ok, (e1[:, 2] * e2[:, 1] - e2[:, 2] * e1[:, 1]) / d, 0.0)
    b = np.where(ok, (e1[:, 0] * e2[:, 2] - e2[:, 0] * e1[:, 2]) / d, 0.0)
    c = np.where(ok, win[:, 0, 2] - a * win[:, 0, 0] - b * win[:, 0, 1], win[:, :, 2].mean(1))
    return np.stack([a, b, c], axis=1)


def rasterize(clip: np.ndarray, triangles: np.ndarray, width: int, height: int) -> Fragments:
    """Visible fragments of triangles (T, 3) with vertex clip coordinates (V, 4).

    Depth test GL_LESS against a cleared depth of 1 (z_ndc in [-1, 1)), the earlier triangle
    winning exact ties. Zero-area triangles produce no fragments."""
    if width <= 0 or height <= 0:
        raise ValueError(f"viewport {width}x{height}: width and height must be positive")
    T = len(triangles)
    rtri, src = _raster_triangles(clip, triangles, width, height)
    win = rtri[..., :3] / rtri[..., 3:4]
    fx = np.rint((win[..., 0] + 1) * width / 2 * SUBPIXEL).astype(np.int64)
    fy = np.rint((win[..., 1] + 1) * height / 2 * SUBPIXEL).astype(np.int64)
    area = (fx[:, 1] - fx[:, 0]) * (fy[:, 2] - fy[:, 0]) - (fx[:, 2] - fx[:, 0]) * (fy[:, 1] - fy[:, 0])
    front = np.zeros(T, bool)
    front[src[area > 0]] = True
    keep = area != 0
    fx, fy, src, win = fx[keep], fy[keep], src[keep], win[keep]
    plane = _depth_plane(win)
    flip = area[keep] < 0                                   # make every triangle CCW
    fx[flip] = fx[flip][:, [0, 2, 1]]
    fy[flip] = fy[flip][:, [0, 2, 1]]
    bias = _edge_bias(fx, fy)
    half = SUBPIXEL // 2
    x0 = np.clip(-((half - fx.min(1)) // SUBPIXEL), 0, width)        # ceil((min - half) / S)
    x1 = np.clip((fx.max(1) - half) // SUBPIXEL, -1, width - 1)
    y0 = np.clip(-((half - fy.min(1)) // SUBPIXEL), 0, height)
    y1 = np.clip((fy.max(1) - half) // SUBPIXEL, -1, height - 1)
    # one span per (triangle, pixel row): for a row the three edge functions are linear in the
    # pixel column, E_i = A_i (S px + S/2) + B_i, so E_i >= bias_i bounds px exactly
    rows = np.maximum(y1 - y0 + 1, 0)
    k = np.repeat(np.arange(len(rows)), rows)
    py = y0[k] + np.arange(rows.sum()) - np.repeat(np.cumsum(rows) - rows, rows)
    cy = (py * SUBPIXEL + half)[:, None]
    ax, ay = fx[k], fy[k]
    bx, by = np.roll(fx, -1, 1)[k], np.roll(fy, -1, 1)[k]
    A = ay - by                                              # (R, 3) coefficient of cx
    rhs = bias[k] - (bx - ax) * (cy - ay) - A * (half - ax)  # need A·S·px >= rhs
    den = A * SUBPIXEL
    safe = np.where(den == 0, 1, den)
    lo = np.where(den > 0, -((-rhs) // safe), np.iinfo(np.int64).min)   # ceil for A > 0
    hi = np.where(den < 0, rhs // safe, np.iinfo(np.int64).max)          # floor for A < 0
    never = np.any((den == 0) & (rhs > 0), axis=1)
    lo = np.maximum(lo.max(axis=1), x0[k])
    hi = np.minimum(hi.min(axis=1), x1[k])
    n = np.where(never, 0, np.maximum(hi - lo + 1, 0))
    ctri = clip[triangles]
    nearest = np.full(width * height, np.iinfo(np.int64).max)  # 24-bit depth << 32 | triangle
    start = 0
    while start < len(n):
        stop = start + max(1, int(np.searchsorted(np.cumsum(n[start:]), FRAGMENT_BUDGET)))
        sel = np.arange(start, min(stop, len(n)))
        start = sel[-1] + 1
        m = n[sel]
        if m.sum() == 0:
            continue
        r = np.repeat(sel, m)
        px = lo[r] + np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
        q = k[r]
        a, b, c = plane[q].T
        z = a * ((px + 0.5) * 2 / width - 1) + b * ((py[r] + 0.5) * 2 / height - 1) + c
        ok = (z >= -1) & (z < 1)
        depth = np.rint((z[ok] + 1) / 2 * DEPTH_MAX).astype(np.int64)
        np.minimum.at(nearest, ((height - 1 - py[r]) * width + px)[ok], (depth << 32) | src[q][ok])
    pix = np.flatnonzero(nearest != np.iinfo(np.int64).max)
    tri = nearest[pix] & 0xFFFFFFFF
    row, col = np.divmod(pix, width)
    uv = np.stack([(col + 0.5) * 2 / width - 1, (height - 1 - row + 0.5) * 2 / height - 1], axis=1)
    return Fragments(width, height, pix.astype(np.int64), tri.astype(np.int32),
                     triangles[tri].astype(np.int32), _homogeneous_bary(np, ctri[tri], uv),
                     uv, front)


# ----------------------------------------------------------------------------- interpolation
def interpolate(front: jax.Array, back: jax.Array | None, frags: Fragments,
                bary: jax.Array | None = None, flat_vertex: np.ndarray | None = None) -> jax.Array:
    """Fragment colors (P, 3) from vertex colors (V, 3).

    Gouraud: Σ_k b_k c_k with perspective-correct `bary` (default: the cached ones). Flat:
    `flat_vertex` (P,) the provoking vertex id of each fragment's triangle. With two-sided
    lighting `back` colors are taken where the triangle faces away: one gather from the
    stacked (front; back) table with the row offset by V there."""
    table, idx = front, jnp.asarray(frags.vertex if flat_vertex is None else flat_vertex)
    if back is not None:
        table = jnp.concatenate([front, back])
        away = ~jnp.asarray(frags.pixel_front)
        idx = idx + front.shape[0] * (away[:, None] if idx.ndim == 2 else away)
    if flat_vertex is not None:
        return table[idx]
    b = jnp.asarray(frags.bary, front.dtype) if bary is None else bary
    return jnp.einsum("pk,pkc->pc", b, table[idx])


def composite(colors: jax.Array, frags: Fragments, background) -> jax.Array:
    """(height, width, 3) image: fragment colors (P, 3) over the background RGB. A fragment
    whose pixel index is past the image (padding, calib.problem.batch) is dropped."""
    img = jnp.broadcast_to(jnp.asarray(background, colors.dtype), (frags.height * frags.width, 3))
    return img.at[jnp.asarray(frags.pixel)].set(colors, mode="drop").reshape(
        frags.height, frags.width, 3)
