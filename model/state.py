"""OpenGL lighting state as JAX pytrees: `Light`, `Material`, `LightModel`, `Lighting`.

Every numeric GL parameter is a JAX array leaf (gradients flow to all of them); switches that
decide which code exists (a light's `enabled`, its `frame`, `local_viewer`, `two_side`) are static
fields. Defaults and valid ranges come from the one table of GL values, `model.fields`
(OpenGL's, 2.1 specification, Table 2.10); `validate` refuses what `glLight`/`glMaterial`
refuse with GL_INVALID_VALUE.

Shapes: colors (4,) RGBA, `position` (4,) xyzw, `spot_direction` (3,), scalars ().
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .fields import FIELDS, MAX_LIGHTS, Field, names

COLOR_KEYS = names("material")[:4]  # ambient, diffuse, specular, emission


class StateError(ValueError):
    """A GL-invalid or malformed lighting value; the message names where, what and the range."""


def _f(x, shape=()) -> jax.Array:
    a = jnp.asarray(np.asarray(x, dtype=np.float32))
    if a.shape != shape:
        raise StateError(f"expected shape {shape}, got {a.shape}")
    return a


def leaves(kind: str, values: dict, index: int = 0, fill: bool = True) -> dict:
    """The model leaves of `kind` from keyword `values`, OpenGL's defaults for the rest
    (`fill=False`: only the given ones): float32 arrays of the field's size for numbers,
    bools and strings as they are."""
    known = names(kind)
    bad = sorted(set(values) - set(known))
    if bad:
        raise StateError(f"{kind} has no field(s) {', '.join(bad)}; its fields: {', '.join(known)}")
    out = {}
    for f in FIELDS[kind]:
        if not fill and f.name not in values:
            continue
        v = values.get(f.name, f.default_for(index))
        if not f.numeric:
            v = bool(v) if f.components == "bool" else str(v)
            if f.choices and v not in f.choices:
                raise StateError(f"{f.name} must be one of {', '.join(map(repr, f.choices))}, "
                                 f"got {v!r}")
        elif v is not None:
            v = _f(v, (f.size,) if f.components else ())
        out[f.name] = v
    return out


class Material(eqx.Module):
    """glMaterial state of one face. `back` is the back-face material (None: same as front)."""

    ambient: jax.Array
    diffuse: jax.Array
    specular: jax.Array
    emission: jax.Array
    shininess: jax.Array
    back: "Material | None" = None

    @staticmethod
    def make(back: "Material | None" = None, **values) -> "Material":
        """A material with OpenGL's defaults for every field not given (model.fields)."""
        return Material(**leaves("material", values), back=back)

    @property
    def back_or_front(self) -> "Material":
        return self if self.back is None else self.back


class Light(eqx.Module):
    """glLight state of one light. `position` is as passed to glLightfv in `frame`:
    "world" (set right after gluLookAt: fixed in the world, the default) or "eye" (identity
    modelview: a headlight that moves with the camera)."""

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
    frame: str = eqx.field(static=True, default="world")

    @staticmethod
    def make(index: int = 0, **values) -> "Light":
        """GL_LIGHT<index> with OpenGL's defaults for every field not given (diffuse and
        specular white for light 0 only)."""
        return Light(**leaves("light", values, index))


class LightModel(eqx.Module):
    """glLightModel state: global ambient (4,), local viewer and two-sided lighting."""

    ambient: jax.Array
    local_viewer: bool = eqx.field(static=True, default=False)
    two_side: bool = eqx.field(static=True, default=False)

    @staticmethod
    def make(**values) -> "LightModel":
        return LightModel(**leaves("light_model", values))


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
def check(where: str, f: Field, value) -> None:
    """Raise StateError naming `where` and the valid range where `value` is not valid for `f`."""
    v = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise StateError(f"{where}: non-finite value {v.tolist()}; valid: {f.range_text()}")
    if not f.valid(v):
        raise StateError(f"{where} = {v.tolist()} is outside the valid range {f.range_text()} "
                         "(OpenGL refuses it with GL_INVALID_VALUE)")


def check_all(obj, kind: str, where: str) -> None:
    """`check` every numeric field of a model object of `kind` (None fields skipped)."""
    for f in FIELDS[kind]:
        if f.numeric and getattr(obj, f.name) is not None:
            check(f"{where}.{f.name}", f, getattr(obj, f.name))


def validate_material(m: Material, where: str) -> None:
    check_all(m, "material", where)
    if m.back is not None:
        if m.back.back is not None:
            raise StateError(f"{where}.back: a back material has no back material of its own")
        validate_material(m.back, f"{where}.back")


def validate(lighting: Lighting, where: str = "") -> None:
    """Raise StateError naming `where`, the key and its valid range for any GL-invalid value."""
    pre = f"{where}: " if where else ""
    if len(lighting.lights) > MAX_LIGHTS:
        raise StateError(f"{pre}lights: {len(lighting.lights)} lights given; OpenGL has at most "
                         f"{MAX_LIGHTS} (GL_LIGHT0..GL_LIGHT7)")
    for i, light in enumerate(lighting.lights):
        check_all(light, "light", f"{pre}lights[{i}]")
    for name, m in lighting.materials.items():
        validate_material(m, f"{pre}materials.{name}")
    check_all(lighting.light_model, "light_model", f"{pre}light_model")
