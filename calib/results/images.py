"""The images of a fitted state, computed once per fit and shared by the diagnosis, the
outliers, the plots and the held-out views.

    images = fitted_images(problem, state)       # (H, W, 3) float64 per fitted view
    image, covered = view_image(scene, i, state) # any view of the scene (e.g. held out)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from model.lighting import lighting_key
from model.render import image, prepare
from model.scene import resolve_lighting

from ..problem.batch import each, stack
from ..problem.residual import view_lighting
from ..solve.programs import compiled


def _images(_, batches, state) -> list:
    return each(batches, lambda v: image(v.geometry, view_lighting(v, state), v.key,
                                         jnp.float64), cut=None)


def fitted_images(problem, state) -> list[np.ndarray]:
    """(H, W, 3) float64 unrounded image of `state` in every fitted view of `problem` (one
    program for all views)."""
    batches = stack(problem.views)
    return [np.asarray(x) for x in compiled(_images, None, batches, state)(batches, state)]


def _scene_image(key, geometry, lighting) -> jax.Array:
    return image(geometry, lighting, key, jnp.float64)


def view_image(scene, i: int, state) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) float64 image of `state` (calib.problem.State) in view i of `scene`, and
    (H, W) bool the pixels the scene covers."""
    cam = scene.views[i].camera
    lighting = resolve_lighting(state.lighting, state.rig, cam.eye, cam.center)
    geometry = prepare(scene, i)
    key = lighting_key(lighting)
    image = compiled(_scene_image, key, geometry, lighting)(geometry, lighting)
    return np.asarray(image), geometry.frags.coverage()
