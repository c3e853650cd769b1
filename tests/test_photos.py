"""The shipped light-stage set (examples/photos): its scene loads as written, each shot has a
light of its own, and every counted pixel lies on the GL mesh's coverage of that shot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.problem.targets import load_mask
from model import load_scene
from model.render import prepare

PHOTOS = Path(__file__).resolve().parents[1] / "examples" / "photos"


def test_photos_scene_masks_on_gl_coverage():
    scene = load_scene(PHOTOS / "scene.toml")
    assert len(scene.views) == 12
    assert sum(v.holdout for v in scene.views) == 4
    directions = {tuple(np.round(np.asarray(v.lights[0]["position"], float), 4).tolist())
                  for v in scene.views}
    assert len(directions) == 12                        # one light of its own per shot
    assert all(d[3] == 0.0 for d in directions)         # directional
    for i, view in enumerate(scene.views):
        assert view.encoding == "linear" and view.target.exists()
        counted = load_mask(scene, i)
        coverage = np.asarray(prepare(scene, i).frags.coverage())
        assert counted.sum() > 1000
        assert not (counted & ~coverage).any(), f"view {i}: counted pixels off the GL mesh"


def test_photos_notebook(notebook):
    """notebooks/photos.ipynb fits the shipped set: 8 shots jointly (held-out scores with and
    without each shot's own lamp intensity) and shot 0 alone, and asserts that the joint fit's
    held-out mean ΔE00 is the lower (issue 22's floor on the shipped photos)."""
    notebook("photos.ipynb")
