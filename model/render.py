"""Composing the renderer: rasterize a view once, then shade it as often as lighting changes.

    geometry = prepare(scene, view)          # numpy, once: visibility, compact vertex set
    colors   = shade(geometry, lighting)     # JAX, every iteration: (P, 3) fragment colors
    image    = composite(colors, ...)        # (H, W, 3)

Only vertices of visible triangles are lit. The framebuffer stores round(255 v), v the
fragment's value as written (model.framebuffer): its color c, or sRGB(c) with the scene's
`framebuffer_srgb`; the background is the cleared buffer's value, encoded alike.

Shade models: "smooth" (Gouraud: lit at vertices, colors interpolated), "flat" (the provoking
vertex's color) as OpenGL 1.x draws them, and "phong": the same lighting equation evaluated
per fragment at the perspective-correct interpolation of the eye-space position and normal.
Phong is not OpenGL 1.x; it is how shader-based renderers use these constants.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .budget import check_view
from .framebuffer import cleared, written
from .lighting import LightingKey, lighting_key, shade_points, shade_vertices
from .raster import Fragments, clip_coordinates, composite, interpolate, rasterize
from .scene import Scene
from .state import Lighting


class ViewGeometry(eqx.Module):
    """What one view's lighting needs, fixed while lighting is fitted.

    frags: fragments with vertex ids into the compact vertex set of U visible vertices;
    eye_positions, eye_normals (U, 3) float64; material (U,) int32; clip (U, 4) float64;
    modelview (4, 4); material_names: what `material` indexes; flat_vertex (P,) compact
    provoking vertex per fragment, or None (smooth, phong); phong: light per fragment;
    srgb: fragments are sRGB-encoded as they are written (GL_FRAMEBUFFER_SRGB); background:
    the cleared color buffer's value (the scene's background, encoded where `srgb`).
    A pytree (arrays are leaves), so it can be passed into jitted functions as data."""

    frags: Fragments
    eye_positions: np.ndarray
    eye_normals: np.ndarray
    material: np.ndarray
    clip: np.ndarray
    modelview: np.ndarray
    flat_vertex: np.ndarray | None
    background: tuple[float, float, float] = eqx.field(static=True)
    material_names: tuple[str, ...] = eqx.field(static=True)
    phong: bool = eqx.field(static=True, default=False)
    srgb: bool = eqx.field(static=True, default=False)


def prepare(scene: Scene, view: int = 0) -> ViewGeometry:
    """Rasterize view `view` of `scene` (its own geometry, `Scene.mesh_for`) once and keep only
    what its lighting reads (model.budget.BudgetError first when that would need more memory
    than there is)."""
    cam = scene.views[view].camera
    mesh = scene.mesh_for(view)
    check_view(scene.width, scene.height, len(mesh.triangles), "render", where=scene.path)
    clip = clip_coordinates(cam.projection, cam.modelview, mesh.positions)
    frags = rasterize(clip, mesh.triangles, scene.width, scene.height)
    used, compact = np.unique(frags.vertex, return_inverse=True)
    compact = compact.reshape(frags.vertex.shape).astype(np.int32)
    flat = None
    if scene.shade_model == "flat":
        prov = mesh.triangles[frags.tri, mesh.provoking[frags.tri]]
        flat = np.searchsorted(used, prov).astype(np.int32)
    frags = Fragments(frags.width, frags.height, frags.pixel, frags.tri, compact, frags.bary,
                      frags.ndc, frags.front)
    mv = cam.modelview
    normal_matrix = np.linalg.inv(mv[:3, :3]).T
    eye = mesh.positions[used] @ mv[:3, :3].T + mv[:3, 3]
    return ViewGeometry(frags, eye, mesh.normals[used] @ normal_matrix.T,
                        mesh.material[used].astype(np.int32), clip[used], mv, flat,
                        cleared(scene.background, scene.framebuffer_srgb),
                        tuple(mesh.material_names), scene.shade_model == "phong",
                        scene.framebuffer_srgb)


def vertex_colors(geometry: ViewGeometry, lighting: Lighting, key: LightingKey | None = None,
                  dtype=jnp.float32) -> tuple[jax.Array, jax.Array | None]:
    """Clamped (U, 3) front and back (None unless two-sided) colors of the visible vertices."""
    key = lighting_key(lighting) if key is None else key
    return shade_vertices(key, lighting, jnp.asarray(geometry.eye_positions, dtype),
                          jnp.asarray(geometry.eye_normals, dtype),
                          jnp.asarray(geometry.material), geometry.modelview,
                          geometry.material_names)


def fragment_colors(geometry: ViewGeometry, lighting: Lighting, frags: Fragments,
                    key: LightingKey | None = None, dtype=jnp.float32) -> jax.Array:
    """(P, 3) per-fragment lighting ("phong") of `frags` (the geometry's fragments or a
    subset of them): position and normal interpolated perspective-correctly, then lit."""
    key = lighting_key(lighting) if key is None else key
    b = jnp.asarray(frags.bary, dtype)
    corner = jnp.asarray(frags.vertex)
    at = lambda x: jnp.einsum("pk,pkc->pc", b, jnp.asarray(x, dtype)[corner])
    back = ~jnp.asarray(frags.front)[jnp.asarray(frags.tri)]
    return shade_points(key, lighting, at(geometry.eye_positions), at(geometry.eye_normals),
                        jnp.asarray(geometry.material)[corner[:, 0]], geometry.modelview,
                        geometry.material_names, back)


def shade(geometry: ViewGeometry, lighting: Lighting, key: LightingKey | None = None,
          dtype=jnp.float32, sel=None) -> jax.Array:
    """(P, 3) the values `geometry`'s fragments write under `lighting` (their colors, or the
    colors sRGB-encoded with `geometry.srgb`), computed in `dtype`; sel (Q,): only those
    fragments, (Q, 3) (only they are interpolated or lit: a subset costs its size)."""
    frags, flat = geometry.frags, geometry.flat_vertex
    if sel is not None:
        sel = jnp.asarray(sel)
        frags = eqx.tree_at(lambda f: (f.pixel, f.tri, f.vertex, f.bary, f.ndc), frags,
                            tuple(jnp.asarray(a)[sel] for a in
                                  (frags.pixel, frags.tri, frags.vertex, frags.bary, frags.ndc)))
        flat = None if flat is None else jnp.asarray(flat)[sel]
    if geometry.phong:
        colors = fragment_colors(geometry, lighting, frags, key, dtype)
    else:
        front, back = vertex_colors(geometry, lighting, key, dtype)
        colors = interpolate(front, back, frags, flat_vertex=flat)
    return written(colors, geometry.srgb)


def image(geometry: ViewGeometry, lighting: Lighting, key: LightingKey | None = None,
          dtype=jnp.float32) -> jax.Array:
    """(H, W, 3) float image in [0, 1], row 0 at the top."""
    return composite(shade(geometry, lighting, key, dtype), geometry.frags, geometry.background)


def render(scene: Scene, view: int = 0, dtype=jnp.float32) -> np.ndarray:
    """(H, W, 3) float image of view `view`, as the model computes it."""
    return np.asarray(image(prepare(scene, view), scene.lighting_for(view), dtype=dtype))


def to_uint8(img) -> np.ndarray:
    """The 8-bit framebuffer value round(255 c) of a float image in [0, 1]."""
    return np.rint(np.clip(np.asarray(img, np.float64), 0, 1) * 255).astype(np.uint8)
