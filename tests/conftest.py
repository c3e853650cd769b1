"""Shared test setup: float64 available, and real OpenGL (Mesa through OSMesa) required.

In CI (CI=true) a missing OSMesa is a failure, not a skip: the oracle tests are the truth."""

import os

import pytest

import model  # noqa: F401  (enables jax float64)


@pytest.fixture(scope="session")
def gl():
    """`render_gl(scene, view=0, lighting=None) -> (H, W, 3) uint8` from real OpenGL."""
    from model.opengl import _gl, render_gl

    try:
        _gl()
    except RuntimeError as e:
        if os.environ.get("CI"):
            raise
        pytest.skip(str(e))
    return render_gl
