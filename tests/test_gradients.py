"""Gradients of an image loss against central finite differences, float64, every parameter."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import tomli_w
from jax.flatten_util import ravel_pytree

from model import (astype, barycentrics, image, interpolate, lighting_key, loads_scene, prepare,
                   vertex_colors)
from model.raster import composite

SCENE = {
    "viewport": {"width": 48, "height": 36},
    "camera": {"fovy": 40.0, "near": 1.0, "far": 40.0, "eye": [2.0, 1.5, 4.0],
               "center": [0, 0, 0]},
    "light_model": {"ambient": [0.15, 0.12, 0.1, 1], "local_viewer": True, "two_side": True},
    "materials": {
        "a": {"ambient": [0.2, 0.25, 0.3, 1], "diffuse": [0.35, 0.3, 0.25, 1],
              "specular": [0.3, 0.35, 0.4, 1], "emission": [0.02, 0.03, 0.01, 1],
              "shininess": 12.0,
              "back": {"ambient": [0.1, 0.2, 0.1, 1], "diffuse": [0.3, 0.2, 0.1, 1],
                       "specular": [0.2, 0.2, 0.2, 1], "emission": [0.01, 0.0, 0.02, 1],
                       "shininess": 5.0}},
        "b": {"ambient": [0.15, 0.1, 0.2, 1], "diffuse": [0.2, 0.3, 0.35, 1],
              "specular": [0.25, 0.2, 0.2, 1], "emission": [0.0, 0.01, 0.02, 1],
              "shininess": 30.0}},
    "lights": [
        {"position": [1.5, 2.0, 2.5, 1.0], "frame": "world", "spot_direction": [-0.5, -0.7, -1],
         "spot_cutoff": 60.0, "spot_exponent": 3.0, "constant_attenuation": 0.9,
         "linear_attenuation": 0.1, "quadratic_attenuation": 0.02,
         "ambient": [0.1, 0.1, 0.1, 1], "diffuse": [0.6, 0.55, 0.5, 1],
         "specular": [0.5, 0.5, 0.5, 1]},
        {"position": [-1.0, 0.5, 1.0, 0.0], "frame": "eye", "diffuse": [0.3, 0.35, 0.4, 1],
         "specular": [0.3, 0.3, 0.3, 1], "ambient": [0.05, 0.05, 0.05, 1]},
        {"position": [0.0, -2.0, 3.0, 1.0], "frame": "eye", "diffuse": [0.2, 0.2, 0.25, 1],
         "specular": [0.2, 0.25, 0.2, 1], "linear_attenuation": 0.2},
    ],
    "objects": [{"mesh": "sphere", "material": "a", "params": {"radius": 1.0}},
                {"mesh": "box", "material": "b", "params": {"size": 0.8},
                 "translate": [1.2, 0.3, -0.5]}],
}


def _loss_fn(scene):
    geometry = prepare(scene)
    lighting = astype(scene.lighting, jnp.float64)
    target = np.random.default_rng(1).uniform(0, 1, (scene.height, scene.width, 3))
    arrays, static = eqx.partition(lighting, eqx.is_array)
    flat, unravel = ravel_pytree(arrays)
    key = lighting_key(lighting)

    def loss(x):
        img = image(geometry, eqx.combine(unravel(x), static), key, dtype=jnp.float64)
        return jnp.sum((img - target) ** 2)

    return loss, flat, unravel


def _check(loss, x0, names, h=1e-6):
    g = np.asarray(jax.grad(loss)(x0))
    lf = jax.jit(loss)
    fd = np.array([(lf(x0.at[i].add(h)) - lf(x0.at[i].add(-h))) / (2 * h)
                   for i in range(len(x0))])
    scale = np.abs(fd).max()
    err = np.abs(g - fd) / np.maximum(np.abs(fd), 1e-3 * scale)
    worst = int(np.argmax(err))
    assert err.max() < 1e-4, f"{names[worst]}: grad {g[worst]} vs finite difference {fd[worst]}"
    return g


def _names(unravel, n):
    """Leaf path of every component of the flat parameter vector."""
    leaves = jax.tree_util.tree_flatten_with_path(unravel(jnp.arange(n, dtype=jnp.float64)))[0]
    out = [""] * n
    for path, leaf in leaves:
        for i in np.atleast_1d(np.asarray(leaf)).astype(int):
            out[i] = jax.tree_util.keystr(path)
    return out


@pytest.mark.parametrize("shade_model", ["smooth", "flat"])
def test_every_lighting_parameter_gradient_matches_finite_differences(shade_model, tmp_path):
    doc = {**SCENE, "render": {"shade_model": shade_model}}
    scene = loads_scene(tomli_w.dumps(doc), tmp_path)
    loss, x0, unravel = _loss_fn(scene)
    names = _names(unravel, len(x0))
    g = _check(loss, x0, names)
    touched = {names[i] for i in np.flatnonzero(np.abs(g) > 0)}
    # every RGB color, position, direction, attenuation, exponent and shininess moves the image
    for must in ("diffuse", "specular", "ambient", "emission", "position", "spot_direction",
                 "spot_exponent", "constant_attenuation", "linear_attenuation",
                 "quadratic_attenuation", "shininess", "light_model"):
        assert any(must in n for n in touched), f"no gradient reaches any {must}"


def test_image_gradient_in_vertex_positions(tmp_path):
    """Barycentrics are differentiable in vertex positions (visibility held fixed)."""
    scene = loads_scene(tomli_w.dumps(SCENE), tmp_path)
    geometry = prepare(scene)
    lighting = astype(scene.lighting, jnp.float64)
    front, back = vertex_colors(geometry, lighting, dtype=jnp.float64)
    clip0 = jnp.asarray(geometry.clip)
    w = np.random.default_rng(2).uniform(0, 1, (len(geometry.frags.pixel), 3))

    def loss(x):
        clip = clip0.at[:, :2].add(x.reshape(-1, 2))
        col = interpolate(front, back, geometry.frags, bary=barycentrics(clip, geometry.frags))
        return jnp.sum(w * col)

    x0 = jnp.zeros(clip0.shape[0] * 2)
    idx = np.random.default_rng(3).choice(len(x0), 40, replace=False)
    g = np.asarray(jax.grad(loss)(x0))
    h = 1e-6
    lf = jax.jit(loss)
    fd = np.array([(lf(x0.at[i].add(h)) - lf(x0.at[i].add(-h))) / (2 * h) for i in idx])
    np.testing.assert_allclose(g[idx], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max())
    # cached barycentrics equal the differentiable formula at the rasterized positions
    np.testing.assert_allclose(barycentrics(clip0, geometry.frags), geometry.frags.bary, atol=1e-12)
    assert composite(front[:1].repeat(len(w), 0), geometry.frags, (0, 0, 0)).shape == (36, 48, 3)
