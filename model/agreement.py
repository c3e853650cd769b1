"""How closely the model's image agrees with real OpenGL's, on the measures the project's
oracle tests assert (docs/opengl.md): the fraction of pixels within 1/255 in every channel, the
coverage IoU, and pixels off by more than 1/255 inside a triangle (no edge rule explains them).

    agreement(scene, render_gl(scene)).assert_ok("label")
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .render import prepare, render, to_uint8


@dataclass
class Agreement:
    within: float        # fraction of pixels within 1/255 in every channel
    iou: float           # covered-pixel IoU
    interior_bad: int    # pixels off by more than 1/255 whose 3x3 neighborhood is one triangle
    max_diff: int

    def assert_ok(self, label=""):
        assert self.within >= 0.995, f"{label}: only {self.within:.4%} of pixels within 1/255"
        assert self.iou >= 0.995, f"{label}: coverage IoU {self.iou:.4f} < 0.995"
        assert self.interior_bad == 0, f"{label}: {self.interior_bad} interior pixels off > 1/255"


def tri_ids(frags) -> np.ndarray:
    """(H, W) int triangle id per pixel, -1 where nothing is drawn."""
    ids = np.full(frags.width * frags.height, -1, np.int64)
    ids[frags.pixel] = frags.tri
    return ids.reshape(frags.height, frags.width)


def agreement(scene, gl_image: np.ndarray, view: int = 0) -> Agreement:
    """Compare the model's 8-bit render of `scene` with an OpenGL image of it."""
    ours = to_uint8(render(scene, view))
    diff = np.abs(ours.astype(int) - gl_image.astype(int)).max(axis=-1)
    geometry = prepare(scene, view)
    ids = tri_ids(geometry.frags)
    bg = np.rint(np.asarray(geometry.background) * 255).astype(int)   # the cleared buffer
    ours_cov = ids >= 0
    gl_cov = np.any(gl_image.astype(int) != bg, axis=-1) | (ours_cov & (diff <= 1))
    iou = (ours_cov & gl_cov).sum() / max((ours_cov | gl_cov).sum(), 1)
    pad = np.pad(ids, 1, constant_values=-2)
    h, w = ids.shape
    same = np.ones_like(ids, bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            same &= pad[dy:dy + h, dx:dx + w] == ids
    interior = same & ours_cov
    return Agreement(float((diff <= 1).mean()), float(iou), int((interior & (diff > 1)).sum()),
                     int(diff.max()))
