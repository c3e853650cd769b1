"""GL/GLU cameras: gluPerspective, glFrustum, glOrtho, gluLookAt and the viewport transform.

Matrices are (4, 4) float64 numpy arrays acting on column vectors (`M @ [x, y, z, 1]`), built
exactly as the GL 2.1 specification and the GLU 1.3 manual write them. Mesa keeps matrices in
float32; geometry here is projected in float64, which agrees to well below a pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class CameraError(ValueError):
    """A camera that GL would refuse or that projects nothing."""


def perspective(fovy: float, aspect: float, near: float, far: float) -> np.ndarray:
    """gluPerspective: `f = cot(fovy/2)`; fovy in degrees, 0 < fovy < 180, 0 < near < far."""
    if not (0.0 < fovy < 180.0):
        raise CameraError(f"camera.fovy = {fovy} is outside the valid range (0, 180) degrees")
    if not aspect > 0.0:
        raise CameraError(f"camera.aspect = {aspect} must be > 0")
    if not (0.0 < near < far):
        raise CameraError(f"camera.near = {near}, camera.far = {far}: need 0 < near < far")
    f = 1.0 / np.tan(np.radians(fovy) / 2.0)
    return np.array([[f / aspect, 0, 0, 0],
                     [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], dtype=np.float64)


def frustum(left: float, right: float, bottom: float, top: float, near: float,
            far: float) -> np.ndarray:
    """glFrustum (GL 2.1, eq. 2.8): 0 < near < far, left != right, bottom != top."""
    if not (0.0 < near < far) or left == right or bottom == top:
        raise CameraError(f"camera frustum ({left}, {right}, {bottom}, {top}, {near}, {far}): "
                          "need 0 < near < far, left != right, bottom != top")
    return np.array([[2 * near / (right - left), 0, (right + left) / (right - left), 0],
                     [0, 2 * near / (top - bottom), (top + bottom) / (top - bottom), 0],
                     [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
                     [0, 0, -1, 0]], dtype=np.float64)


def ortho(left: float, right: float, bottom: float, top: float, near: float,
          far: float) -> np.ndarray:
    """glOrtho (GL 2.1, eq. 2.9): left != right, bottom != top, near != far."""
    if left == right or bottom == top or near == far:
        raise CameraError(f"camera ortho ({left}, {right}, {bottom}, {top}, {near}, {far}): "
                          "need left != right, bottom != top, near != far")
    return np.array([[2 / (right - left), 0, 0, -(right + left) / (right - left)],
                     [0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)],
                     [0, 0, -2 / (far - near), -(far + near) / (far - near)],
                     [0, 0, 0, 1]], dtype=np.float64)


def look_at(eye, center, up) -> np.ndarray:
    """gluLookAt: the viewing matrix taking world coordinates to eye coordinates."""
    eye, center, up = (np.asarray(v, dtype=np.float64) for v in (eye, center, up))
    fwd = center - eye
    if not np.linalg.norm(fwd) > 0:
        raise CameraError(f"camera.eye = {eye.tolist()} equals camera.center: no view direction")
    fwd = fwd / np.linalg.norm(fwd)
    s = np.cross(fwd, up)
    if not np.linalg.norm(s) > 1e-12 * np.linalg.norm(up):
        raise CameraError(f"camera.up = {up.tolist()} is parallel to the view direction")
    s = s / np.linalg.norm(s)
    u = np.cross(s, fwd)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -fwd
    m[:3, 3] = -m[:3, :3] @ eye
    return m


@dataclass(frozen=True)
class Camera:
    """A projection and a viewing matrix, and the gluLookAt arguments that made the latter.

    `spec` keeps the scene-file keys (projection kind and its numbers) so a fitted scene can be
    written back as it was read."""

    projection: np.ndarray
    modelview: np.ndarray
    eye: tuple[float, float, float] = (0.0, 0.0, 0.0)
    center: tuple[float, float, float] = (0.0, 0.0, -1.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    spec: dict = field(default_factory=dict, compare=False)

    @staticmethod
    def make(projection: str = "perspective", *, width: int, height: int, fovy=30.0,
             aspect=None, left=-1.0, right=1.0, bottom=-1.0, top=1.0, near=1.0,
             far=9999999.0, eye=(0.0, 0.0, 0.0), center=(0.0, 0.0, -1.0),
             up=(0.0, 1.0, 0.0)) -> "Camera":
        if projection == "perspective":
            p = perspective(fovy, width / height if aspect is None else aspect, near, far)
        elif projection == "frustum":
            p = frustum(left, right, bottom, top, near, far)
        elif projection == "ortho":
            p = ortho(left, right, bottom, top, near, far)
        else:
            raise CameraError(f"camera.projection = {projection!r}; valid: "
                              "'perspective', 'frustum', 'ortho'")
        spec = dict(projection=projection, fovy=fovy, aspect=aspect, left=left, right=right,
                    bottom=bottom, top=top, near=near, far=far)
        return Camera(p, look_at(eye, center, up), tuple(map(float, eye)),
                      tuple(map(float, center)), tuple(map(float, up)), spec)


def to_window(clip: np.ndarray, width: int, height: int) -> np.ndarray:
    """Clip (..., 4) -> window (..., 3): x_w = (x_ndc+1) w/2, y_w = (y_ndc+1) h/2 (y up),
    z_w = (z_ndc+1)/2. Assumes w > 0 (points in front of the eye)."""
    ndc = clip[..., :3] / clip[..., 3:4]
    return np.stack([(ndc[..., 0] + 1) * width / 2, (ndc[..., 1] + 1) * height / 2,
                     (ndc[..., 2] + 1) / 2], axis=-1)
