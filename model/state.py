"""OpenGL lighting state as JAX pytrees: `Light`, `Material`, `LightModel`, `Lighting`.

Every numeric GL parameter is a JAX array leaf (gradients flow to all of them); switches that
decide which code exists (a light's `enabled`, its `frame`, `local_viewer`, `two_side`) are static
fields. Defaults are OpenGL's (2.1 specification, Table 2.10); `validate` refuses what
`glLight`/`glMaterial` refuse with GL_INVALID_VALUE.

Shapes: colors (4,) RGBA, `position` (4,) xyzw, `spot_direction` (3,), scalars ().
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

MAX_LIGHTS = 8
COLOR_KEYS = ("ambient", "diffuse", "specular", "emission")


class StateError(ValueError):
    """A GL-invalid or malformed lighting value; the message names where, what and the range."""


def _f(x, shape=()) -> jax.Array:
    a = jnp.asarray(np.asarray(x, dtype=np.float32))
    if a.shape != shape:
        raise StateError(f"expected shape {shape}, got {a.shape}")
    return a


class Material(eqx.Module):
    """glMaterial state of one face. `back` is the back-face material (None: same as front)."""

    ambient: jax.Array
    diffuse: jax.Array
    specular: jax.Array
    emission: jax.Array
    shininess: jax.Array
    back: "Material | None" = None

    @staticmethod
    def make(ambient=(0.2, 0.2, 0.2, 1.0), diffuse=(0.8, 0.8, 0.8, 1.0),
             specular=(0.0, 0.0, 0.0, 1.0), emission=(0.0, 0.0, 0.0, 1.0),
             shininess=0.0, back: "Material | None" = None) -> "Material":
        return Material(_f(ambient, (4,)), _f(diffuse, (4,)), _f(specular, (4,)),
                        _f(emission, (4,)), _f(shininess), back)

    @property
    def back_or_front(self) -> "Material":
        return self if self.back is None else self.back


class Light(eqx.Module):
    """glLight state of one light. `position` is as passed to glLightfv in `frame`:
    "world" (set right after gluLookAt: fixed in the world) or "eye" (identity modelview)."""

    ambient: jax.Array
    diffuse: jax.Array
    specular: jax.Array
    position: jax.Array
    spot_direction: jax.Array
    spot_exponent: jax.Array
    spot_cutoff: jax.Array
    constant_attenuation: jax.Array
    linear_attenuation: jax.Array
    quadratic_attenuation: jax.Array
    enabled: bool = eqx.field(static=True, default=True)
    frame: str = eqx.field(static=True, default="eye")

    @staticmethod
    def make(index: int = 0, *, ambient=(0.0, 0.0, 0.0, 1.0), diffuse=None, specular=None,
             position=(0.0, 0.0, 1.0, 0.0), spot_direction=(0.0, 0.0, -1.0),
             spot_exponent=0.0, spot_cutoff=180.0, constant_attenuation=1.0,
             linear_attenuation=0.0, quadratic_attenuation=0.0, enabled=True,
             frame="eye") -> "Light":
        """GL_LIGHT<index> with GL's defaults (diffuse/specular white for light 0 only)."""
        white, black = (1.0, 1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 1.0)
        if diffuse is None:
            diffuse = white if index == 0 else black
        if specular is None:
            specular = white if index == 0 else black
        if frame not in ("world", "eye"):
            raise StateError(f"frame must be 'world' or 'eye', got {frame!r}")
        return Light(_f(ambient, (4,)), _f(diffuse, (4,)), _f(specular, (4,)),
                     _f(position, (4,)), _f(spot_direction, (3,)), _f(spot_exponent),
                     _f(spot_cutoff), _f(constant_attenuation), _f(linear_attenuation),
                     _f(quadratic_attenuation), bool(enabled), frame)


class LightModel(eqx.Module):
    """glLightModel state: global ambient (4,), local viewer and two-sided lighting."""

    ambient: jax.Array
    local_viewer: bool = eqx.field(static=True, default=False)
    two_side: bool = eqx.field(static=True, default=False)

    @staticmethod
    def make(ambient=(0.2, 0.2, 0.2, 1.0), local_viewer=False, two_side=False) -> "LightModel":
        return LightModel(_f(ambient, (4,)), bool(local_viewer), bool(two_side))


class Lighting(eqx.Module):
    """Everything the lighting equation reads: lights (GL_LIGHT0..), materials by name, model.

    Meshes refer to materials by name (`Mesh.material_names`); JAX re-sorts a dict's keys when
    it rebuilds a pytree, so nothing may rely on the order of `materials`."""

    lights: tuple[Light, ...]
    materials: dict[str, Material]
    light_model: LightModel


def astype(tree, dtype):
    """The same pytree with every floating leaf cast to `dtype` (e.g. jnp.float64 for fits)."""
    return jax.tree_util.tree_map(
        lambda x: x.astype(dtype) if isinstance(x, jax.Array) and jnp.issubdtype(x.dtype, jnp.floating) else x,
        tree)


# ---------------------------------------------------------------------------------- validation
def _check_range(where: str, value, lo: float, hi: float, extra: str = "") -> None:
    v = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise StateError(f"{where}: non-finite value {v.tolist()}; valid range [{lo}, {hi}]{extra}")
    if np.any(v < lo) or np.any(v > hi):
        raise StateError(f"{where} = {v.tolist()} is outside the valid range [{lo}, {hi}]{extra} "
                         "(OpenGL refuses it with GL_INVALID_VALUE)")


def _check_finite(where: str, value) -> None:
    v = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise StateError(f"{where}: non-finite value {v.tolist()}; every component must be finite")


def validate_material(m: Material, where: str) -> None:
    for key in COLOR_KEYS:
        _check_finite(f"{where}.{key}", getattr(m, key))
    _check_range(f"{where}.shininess", m.shininess, 0.0, 128.0)
    if m.back is not None:
        if m.back.back is not None:
            raise StateError(f"{where}.back: a back material has no back material of its own")
        validate_material(m.back, f"{where}.back")


def validate_light(light: Light, where: str) -> None:
    for key in ("ambient", "diffuse", "specular", "position", "spot_direction"):
        _check_finite(f"{where}.{key}", getattr(light, key))
    _check_range(f"{where}.spot_exponent", light.spot_exponent, 0.0, 128.0)
    cutoff = float(np.asarray(light.spot_cutoff))
    if not math.isfinite(cutoff) or not (0.0 <= cutoff <= 90.0 or cutoff == 180.0):
        raise StateError(f"{where}.spot_cutoff = {cutoff} is outside the valid range [0, 90] "
                         "and is not 180 (OpenGL refuses it with GL_INVALID_VALUE)")
    for key in ("constant_attenuation", "linear_attenuation", "quadratic_attenuation"):
        _check_range(f"{where}.{key}", getattr(light, key), 0.0, math.inf)


def validate(lighting: Lighting, where: str = "") -> None:
    """Raise StateError naming `where`, the key and its valid range for any GL-invalid value."""
    pre = f"{where}: " if where else ""
    if len(lighting.lights) > MAX_LIGHTS:
        raise StateError(f"{pre}lights: {len(lighting.lights)} lights given; OpenGL has at most "
                         f"{MAX_LIGHTS} (GL_LIGHT0..GL_LIGHT7)")
    for i, light in enumerate(lighting.lights):
        validate_light(light, f"{pre}lights[{i}]")
    for name, m in lighting.materials.items():
        validate_material(m, f"{pre}materials.{name}")
    _check_finite(f"{pre}light_model.ambient", lighting.light_model.ambient)
