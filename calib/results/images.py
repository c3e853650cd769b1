"""The images of a fitted state, computed once per fit and shared by the diagnosis, the
outliers, the plots and the held-out views.

    images = fitted_images(problem, state)            # (H, W, 3) float64 per fitted view
    held = holdout_shots(problem)                     # the held-out views, rasterized once
    images, held_images = fitted_images(problem, state, held)   # all of them, one program
    compile_ahead(problem, held)                      # its program, on a background thread
    image, covered = view_image(scene, i, state)      # any view of the scene

Every view rendered together is one `Shot` (what an image needs: geometry, camera, state key);
shots are stacked by key (calib.problem.batch) and rendered by one program, so the held-out
views cost their render, not a compilation of their own. A held-out view takes the fitted
views' key rule (calib.problem.problem.generic_flags): the same image, and the same key as
theirs wherever its lights are alike, so that it joins their batch.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from model.lighting import LightingKey, lighting_key
from model.render import ViewGeometry, image, prepare
from ..problem.batch import each, stack
from ..problem.residual import own_lighting, view_lighting
from ..solve.programs import ahead, compiled, run_once


class Shot(eqx.Module):
    """One view to render: its geometry, eye and center (where the rig's lights go), key, and
    its index among the scene's views (whose own light values it takes)."""

    geometry: ViewGeometry
    eye: np.ndarray
    center: np.ndarray
    key: LightingKey = eqx.field(static=True)
    index: np.ndarray = 0


def _images(_, batches, state) -> list:
    return each(batches, lambda v: image(v.geometry, view_lighting(v, state), v.key,
                                         jnp.float64), cut=None)


def _shots(problem, held: dict | None) -> list:
    return [Shot(v.geometry, v.eye, v.center, v.key, v.index) for v in problem.views] + \
        list((held or {}).values())


def _render(shots: list, state) -> list[np.ndarray]:
    batches = stack(shots, sizes=lambda _: 0)
    return [np.asarray(x) for x in compiled(_images, None, batches, state)(batches, state)]


def compile_ahead(problem, held: dict | None = None) -> None:
    """Start compiling `fitted_images(problem, ·, held)`'s program and the image errors' on a
    background thread (calib.solve.programs.ahead)."""
    from .errors import compile_ahead as errors_ahead

    batches = stack(_shots(problem, held), sizes=lambda _: 0)
    ahead(_images, None, batches, problem.params.base)
    errors_ahead(*(int(t.counted.sum()) for t in problem.targets))


def holdout_shots(problem) -> dict:
    """{scene index: Shot} of the scene's held-out views that have a target, rasterized."""
    # (imported here: calib.problem.problem imports this package's programs)
    from ..problem.problem import generic_flags

    scene, base = problem.scene, problem.params.base
    keep = generic_flags(problem.params, base)
    out = {}
    for i, view in enumerate(scene.views):
        if view.holdout and view.target is not None:
            cam = view.camera
            lighting = own_lighting(base, i, cam.eye, cam.center)
            out[i] = Shot(prepare(scene, i), np.asarray(cam.eye, np.float64),
                          np.asarray(cam.center, np.float64), lighting_key(lighting, keep),
                          np.int32(i))
    return out


def fitted_images(problem, state, held: dict | None = None):
    """(H, W, 3) float64 unrounded image of `state` in every fitted view of `problem` (one
    program for all views); with `held` ({index: Shot}, `holdout_shots`): (those images,
    {index: image} of the held-out views), all from the same program."""
    images = _render(_shots(problem, held), state)
    if held is None:
        return images
    n = len(problem.views)
    return images[:n], dict(zip(held, images[n:]))


@run_once
def _scene_image(key, geometry, lighting) -> jax.Array:
    return image(geometry, lighting, key, jnp.float64)


def view_image(scene, i: int, state) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) float64 image of `state` (calib.problem.State) in view i of `scene`, and
    (H, W) bool the pixels the scene covers."""
    cam = scene.views[i].camera
    lighting = own_lighting(state, i, cam.eye, cam.center)
    geometry = prepare(scene, i)
    key = lighting_key(lighting)
    image = compiled(_scene_image, key, geometry, lighting)(geometry, lighting)
    return np.asarray(image), geometry.frags.coverage()
