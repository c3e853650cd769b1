"""Parameter paths: which constants a fit changes, how they are tied, and their bounds.

A path names one GL value of a scene: `materials.steel.diffuse`, `materials.steel.back.shininess`,
`lights[5].position` (GL light index), `light_model.ambient`, `rig.diffuse`. In a pattern `*`
matches any one name or index (`materials.*.diffuse`, `lights[*].specular`).

Only components that change an image are fitted: RGB of a color (alpha is not drawn), xyz of a
position (w decides directional or not and stays), all of a spot direction, scalars whole.

Bounds are kept by reparameterization, `value = T(u)` with u unconstrained:
- an interval [lo, hi] (colors [0, 1], spot cutoff [0, 90]): the reflection (triangle wave)
  T(u) = lo + (hi−lo)·tri((u−lo)/(hi−lo)), tri(t) = t on [0, 1], 2−t on [1, 2], period 2.
  |dT/du| is constant, so a value starting on a bound moves off it, and the cost is smooth
  there (|u|² = u²).
- an exponent in [0, 128] (shininess, spot exponent): the same reflection of t in [0, 1], then
  T = expm1(t·log 129). A highlight's width goes with 1/√s, so equal steps in t are equal
  changes of shape; dT/dt = log 129 at 0, so s = 0 is not stuck either.
- a lower bound 0 (attenuation): T(u) = |u|, the same reflection.
- positive (view scale): T(u) = exp(u).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from model.rig import Rig
from model.state import Lighting

COLOR = ("interval", 0.0, 1.0)
FIELDS = {  # field -> (components fitted, bound)
    "ambient": (3, COLOR), "diffuse": (3, COLOR), "specular": (3, COLOR), "emission": (3, COLOR),
    "position": (3, None), "spot_direction": (3, None),
    "spot_exponent": (1, ("log1p", 0.0, 128.0)), "spot_cutoff": (1, ("interval", 0.0, 90.0)),
    "constant_attenuation": (1, ("lower", 0.0)), "linear_attenuation": (1, ("lower", 0.0)),
    "quadratic_attenuation": (1, ("lower", 0.0)), "shininess": (1, ("log1p", 0.0, 128.0)),
    "factors": (3, None), "view_scale": (1, ("positive",)), "attenuation": (1, ("lower", 0.0)),
}
LIGHT_FIELDS = ("ambient", "diffuse", "specular", "position", "spot_direction", "spot_exponent",
                "spot_cutoff", "constant_attenuation", "linear_attenuation",
                "quadratic_attenuation")
MATERIAL_FIELDS = ("ambient", "diffuse", "specular", "emission", "shininess")
RIG_FIELDS = ("ambient", "diffuse", "specular", "factors", "view_scale", "attenuation")


class ParamError(ValueError):
    """A parameter pattern that matches nothing, or a tie of values that cannot be shared."""


class State(eqx.Module):
    """What a fit can change: the scene's lighting (explicit lights) and its rig."""

    lighting: Lighting
    rig: Rig | None
    first_light: int = eqx.field(static=True, default=0)  # GL index of lighting.lights[0]


def make_state(scene) -> State:
    rig = scene.rig
    if rig is not None and rig.attenuation is None:  # materialize the rule so it can be freed
        rig = Rig(rig.ambient, rig.diffuse, rig.specular, rig.factors, rig.view_scale, rig.atten())
    return State(scene.lighting, rig, 5 if scene.rig is not None else 0)


def paths(state: State) -> list[str]:
    """Every parameter path of `state`, in a stable order."""
    out = [f"light_model.ambient"]
    for j, _ in enumerate(state.lighting.lights):
        out += [f"lights[{state.first_light + j}].{f}" for f in LIGHT_FIELDS]
    for name, m in state.lighting.materials.items():
        out += [f"materials.{name}.{f}" for f in MATERIAL_FIELDS]
        if m.back is not None:
            out += [f"materials.{name}.back.{f}" for f in MATERIAL_FIELDS]
    if state.rig is not None:
        out += [f"rig.{f}" for f in RIG_FIELDS]
    return out


def leaf_getter(path: str, first_light: int):
    """The function eqx.tree_at needs to reach the leaf `path` of a State."""
    m = re.fullmatch(r"lights\[(\d+)\]\.(\w+)", path)
    if m:
        j, f = int(m.group(1)) - first_light, m.group(2)
        return lambda s: getattr(s.lighting.lights[j], f)
    m = re.fullmatch(r"materials\.([^.]+)(\.back)?\.(\w+)", path)
    if m:
        name, back, f = m.groups()
        return (lambda s: getattr(s.lighting.materials[name].back, f)) if back else \
            (lambda s: getattr(s.lighting.materials[name], f))
    if path == "light_model.ambient":
        return lambda s: s.lighting.light_model.ambient
    m = re.fullmatch(r"rig\.(\w+)", path)
    if m:
        return lambda s: getattr(s.rig, m.group(1))
    raise ParamError(f"{path!r} is not a parameter path")


def field_of(path: str) -> str:
    return path.rsplit(".", 1)[1]


def match(state: State, pattern: str) -> list[str]:
    """Concrete paths matching `pattern` (`*` = one name or index); none is an error."""
    regex = "".join("[^.\\[\\]]+" if part == "*" else re.escape(part)
                    for part in re.split(r"(\*)", pattern))
    found = [p for p in paths(state) if re.fullmatch(regex, p)]
    if not found:
        hint = ""
        if pattern.startswith("lights[") and state.rig is not None:
            hint = " (lights 0-4 come from the rig: fit rig.* instead)"
        raise ParamError(f"parameter pattern {pattern!r} matches nothing{hint}; paths look like "
                         f"{', '.join(paths(state)[:6])}, ...")
    return found


@dataclass(frozen=True)
class Group:
    """One block of the free vector: a value shared by `paths` (one path unless tied)."""

    paths: tuple[str, ...]
    size: int
    bound: tuple | None

    @property
    def label(self) -> str:
        return self.paths[0] if len(self.paths) == 1 else "tie(" + ", ".join(self.paths) + ")"


def _to_value(u, bound, xp=jnp):
    """Physical value of `u` under `bound`; xp = numpy on the host, jax.numpy when traced."""
    if bound is None:
        return u
    if bound[0] == "interval":
        lo, hi = bound[1], bound[2]
        t = xp.mod((u - lo) / (hi - lo), 2.0)
        return lo + (hi - lo) * xp.where(t <= 1.0, t, 2.0 - t)
    if bound[0] == "log1p":
        t = xp.mod(u, 2.0)
        return xp.expm1(xp.where(t <= 1.0, t, 2.0 - t) * np.log1p(bound[2]))
    if bound[0] == "lower":
        return xp.where(u >= 0, u, -u)
    return xp.exp(u)


def _to_u(value, bound):
    value = np.asarray(value, np.float64)
    if bound is not None and bound[0] == "positive":
        return np.log(value)
    if bound is not None and bound[0] == "log1p":
        return np.log1p(value) / np.log1p(bound[2])
    return value


@dataclass(frozen=True, eq=False)
class Params:
    """Free parameter groups of a fit and the map between the free vector and a State.

    `u` is the unconstrained vector the optimizer sees; `values(u)` the physical values (n,),
    `state(u)` the State with them in place."""

    base: State
    groups: tuple[Group, ...]

    @property
    def size(self) -> int:
        return sum(g.size for g in self.groups)

    def labels(self) -> list[str]:
        """One name per component of the value vector, e.g. `materials.steel.diffuse[g]`."""
        out = []
        for g in self.groups:
            out += [g.label] if g.size == 1 else [f"{g.label}[{'rgb'[i] if _is_color(g) else 'xyz'[i]}]"
                                                  for i in range(g.size)]
        return out

    def _slices(self):
        start = 0
        for g in self.groups:
            yield g, slice(start, start + g.size)
            start += g.size

    def values(self, u: jax.Array | np.ndarray) -> jax.Array | np.ndarray:
        """(n,) physical values of `u` (n,): numpy for a numpy `u` (no device round trips)."""
        xp = np if isinstance(u, np.ndarray) else jnp
        return xp.concatenate([xp.atleast_1d(_to_value(u[s], g.bound, xp))
                               for g, s in self._slices()])

    def state(self, values: jax.Array, base: State | None = None) -> State:
        """`base` (default: the starting state) with the physical `values` (n,) in place."""
        base = self.base if base is None else base
        wheres, leaves = [], []
        for g, s in self._slices():
            for p in g.paths:
                where = leaf_getter(p, base.first_light)
                leaf = where(base)
                v = values[s].astype(leaf.dtype)
                wheres.append(where)
                leaves.append(v.reshape(()) if leaf.ndim == 0 else leaf.at[:g.size].set(v))
        return eqx.tree_at(lambda s: tuple(w(s) for w in wheres), base, tuple(leaves))

    def start_values(self) -> np.ndarray:
        """(n,) physical starting values (the first path of each tie group)."""
        out = []
        for g in self.groups:
            leaf = np.asarray(leaf_getter(g.paths[0], self.base.first_light)(self.base), np.float64)
            out.append(np.atleast_1d(leaf)[:g.size])
        return np.concatenate(out) if out else np.zeros(0)

    def u_of(self, values: np.ndarray) -> np.ndarray:
        """The unconstrained vector of physical `values` (n,) (the reflection is the identity
        inside its interval)."""
        return np.concatenate([np.atleast_1d(_to_u(values[s], g.bound)) for g, s in self._slices()])

    def bounds(self) -> list[tuple[float, float]]:
        out = []
        for g in self.groups:
            b = g.bound
            lohi = (-np.inf, np.inf) if b is None else (b[1], b[2]) if len(b) == 3 else \
                (0.0, np.inf)
            out += [lohi] * g.size
        return out


def _is_color(g: Group) -> bool:
    return field_of(g.paths[0]) in ("ambient", "diffuse", "specular", "emission")


def select(state: State, free: list[str], tie: list[str] = ()) -> Params:
    """Free every path matching a `free` pattern; each `tie` pattern's matches share one value."""
    tied = {}
    for pattern in tie:
        group = tuple(match(state, pattern))
        fields = {field_of(p) for p in group}
        if len(fields) > 1:
            raise ParamError(f"--tie {pattern!r} matches different kinds of value {sorted(fields)}; "
                             "a tie shares one value of one kind")
        for p in group:
            if p in tied:
                raise ParamError(f"{p} is tied by two --tie patterns")
            tied[p] = group
    chosen = []
    for pattern in free:
        for p in match(state, pattern):
            if p not in chosen:
                chosen.append(p)
    for group in dict.fromkeys(tied.values()):
        for p in group:
            if p not in chosen:
                chosen.append(p)
    groups, seen = [], set()
    for p in chosen:
        if p in seen:
            continue
        members = tied.get(p, (p,))
        seen.update(members)
        size, bound = FIELDS[field_of(p)]
        groups.append(Group(members, size, bound))
    if not groups:
        raise ParamError("no free parameters: give --free PATTERN (e.g. 'materials.*.diffuse')")
    return Params(state, tuple(groups))
