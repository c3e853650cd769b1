"""The values a fit changes: the State that holds them, the free groups, and their bounds.

`select(state, free, tie)` frees every path matching a `free` pattern (calib.problem.paths);
each `tie` pattern's matches share one value. Only components that change an image are
fitted (model.fields: RGB of a color, xyz of a position, a scalar whole).

Bounds are kept by reparameterization, `value = T(u)` with u unconstrained, the bound from
model.fields:
- an interval [lo, hi] (a material's colors [0, 1], spot cutoff [0, 90]): the reflection
  (triangle wave)
  T(u) = lo + (hi−lo)·tri((u−lo)/(hi−lo)), tri(t) = t on [0, 1], 2−t on [1, 2], period 2.
  |dT/du| is constant, so a value starting on a bound moves off it, and the cost is smooth
  there (|u|² = u²).
- an exponent in [0, 128] (shininess, spot exponent): the same reflection of t in [0, 1], then
  T = expm1(t·log 129). A highlight's width goes with 1/√s, so equal steps in t are equal
  changes of shape; dT/dt = log 129 at 0, so s = 0 is not stuck either.
- a lower bound 0 (attenuation, a light's colors: GL bounds neither, and a light may be
  brighter than 1): T(u) = |u|, the same reflection.
- positive (view scale, exposure): T(u) = exp(u).
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from model.fields import FIELDS
from model.lighting import LightingKey
from model.perview import view_light
from model.rig import Rig
from model.state import Light, Lighting, leaves

from .paths import ParamPath, Pattern

DEFAULT_FREE = ("materials.*.ambient", "materials.*.diffuse", "materials.*.specular",
                "materials.*.shininess")


class ParamError(ValueError):
    """A parameter pattern that matches nothing, or a tie of values that cannot be shared."""


SWITCHES = ("enabled", "frame")  # a light's keys that decide code, not values


class ViewState(eqx.Module):
    """What a fit can change about one view: its target's exposure (), and per [[lights]]
    entry the values the view sets for it (field name -> leaf; `{}`: the scene's); `switches`:
    per entry the view's own `enabled` and `frame` ((name, value) pairs, static)."""

    exposure: jax.Array
    lights: tuple[dict, ...] = ()
    switches: tuple[tuple, ...] = eqx.field(static=True, default=())

    @staticmethod
    def make(lights: tuple[dict, ...] = (), **values) -> "ViewState":
        """From a view's exposure and its own light keys (model.scene.View.lights: numbers
        and switches, per entry)."""
        return ViewState(**leaves("view", values),
                         lights=tuple({k: v for k, v in own.items() if k not in SWITCHES}
                                      for own in lights),
                         switches=tuple(tuple((k, own[k]) for k in SWITCHES if k in own)
                                        for own in lights))


class State(eqx.Module):
    """What a fit can change: the scene's lighting (explicit lights), its rig and its views."""

    lighting: Lighting
    rig: Rig | None
    views: tuple[ViewState, ...] = ()
    first_light: int = eqx.field(static=True, default=0)  # GL index of lighting.lights[0]


def make_state(scene) -> State:
    """The State of `scene`: its lighting, its rig (with the thesis rule's attenuation made a
    value, so that it can be freed) and each view's exposure."""
    rig = scene.rig
    if rig is not None and rig.attenuation is None:  # materialize the rule so it can be freed
        rig = eqx.tree_at(lambda r: r.attenuation, rig, rig.atten(),
                          is_leaf=lambda x: x is None)
    n = len(scene.lighting.lights)
    views = tuple(ViewState.make(v.lights + ({},) * (n - len(v.lights)), exposure=v.exposure)
                  for v in scene.views)
    return State(scene.lighting, rig, views, scene.first_light)


def _per_view(state: State) -> bool:
    """Whether some view of `state` has a light value of its own."""
    return any(own for v in state.views for own in v.lights)


def view_lights(state: State, index: int) -> tuple[Light, ...]:
    """The [[lights]] of view `index` (an int) of `state`: its own values and switches where it
    has them, the scene's elsewhere."""
    v = state.views[index] if state.views else ViewState.make(exposure=1.0)
    return tuple(view_light(light, {**(v.lights[k] if k < len(v.lights) else {}),
                                    **dict(v.switches[k] if k < len(v.switches) else ())})
                 for k, light in enumerate(state.lighting.lights))


def batch_lights(state: State, index, key: LightingKey) -> tuple[Light, ...]:
    """The [[lights]] of the view at `index` (traced: a view of a batch of views that share
    `key`, their LightingKey, which holds their switches): per value some view sets, the
    views' values stacked and taken at `index`."""
    out = []
    for k, light in enumerate(state.lighting.lights):
        lk = key.lights[state.first_light + k]
        own = {"enabled": lk is not None}
        if lk is not None:
            own["frame"] = "eye" if lk.eye else "world"
        if _per_view(state):
            for name in _fields("light"):
                if any(name in v.lights[k] for v in state.views):
                    own[name] = jnp.stack([v.lights[k].get(name, getattr(light, name))
                                           for v in state.views])[index]
        out.append(view_light(light, own))
    return tuple(out)


def _fields(kind: str) -> list[str]:
    return [f.name for f in FIELDS[kind] if f.numeric]


def all_paths(state: State) -> list[ParamPath]:
    """Every parameter path of `state`, in a stable order."""
    out = [ParamPath("light_model", None, f) for f in _fields("light_model")]
    for j, _ in enumerate(state.lighting.lights):
        out += [ParamPath("light", state.first_light + j, f) for f in _fields("light")]
    for name, m in state.lighting.materials.items():
        out += [ParamPath("material", name, f) for f in _fields("material")]
        if m.back is not None:
            out += [ParamPath("material", name, f, back=True) for f in _fields("material")]
    if state.rig is not None:
        out += [ParamPath("rig", None, f) for f in _fields("rig")]
    for i, _ in enumerate(state.views):
        out += [ParamPath("view", i, f) for f in _fields("view")]
    for i, _ in enumerate(state.views):
        for k, _ in enumerate(state.lighting.lights):
            out += [ParamPath("view_light", (i, k), f) for f in _fields("light")]
    return out


def view_of(p: ParamPath) -> int | None:
    """The view a value belongs to (its exposure, its own light value), or None."""
    return p.owner if p.kind == "view" else p.owner[0] if p.kind == "view_light" else None


def match(state: State, pattern: str) -> list[ParamPath]:
    """Concrete paths matching `pattern`; none is an error."""
    pat = Pattern(pattern)
    every = all_paths(state)
    found = [p for p in every if pat.matches(p)]
    if not found:
        hint = ""
        if pattern.startswith("lights[") and state.rig is not None:
            hint = " (lights 0-4 come from the rig: fit rig.* instead)"
        raise ParamError(f"parameter pattern {pattern!r} matches nothing{hint}; paths look like "
                         f"{', '.join(map(str, every[:6]))}, ...")
    return found


@dataclass(frozen=True)
class Group:
    """One block of the free vector: a value shared by `paths` (one path unless tied)."""

    paths: tuple[ParamPath, ...]

    @property
    def field(self):
        return self.paths[0].field

    @property
    def size(self) -> int:
        return self.field.fitted

    @property
    def bound(self) -> tuple | None:
        return self.field.bound

    @property
    def label(self) -> str:
        return str(self.paths[0]) if len(self.paths) == 1 else \
            "tie(" + ", ".join(map(str, self.paths)) + ")"

    def labels(self) -> list[str]:
        """One name per component, e.g. `materials.steel.diffuse[g]`."""
        letters = self.field.component_names()
        return [f"{self.label}[{c}]" for c in letters] if letters else [self.label]


def to_value(u, bound, xp=jnp):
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


def to_u(value, bound):
    value = np.asarray(value, np.float64)
    if bound is not None and bound[0] == "positive":
        return np.log(value)
    if bound is not None and bound[0] == "log1p":
        return np.log1p(value) / np.log1p(bound[2])
    return value


def bounds_of(bound) -> tuple[float, float]:
    """(lo, hi) of a bound (±inf where open)."""
    if bound is None:
        return (-np.inf, np.inf)
    if bound[0] in ("interval", "log1p"):
        return (bound[1], bound[2])
    return (bound[1], np.inf) if bound[0] == "lower" else (0.0, np.inf)


@dataclass(frozen=True, eq=False)
class Params:
    """Free parameter groups of a fit and the map between the free vector and a State.

    `u` is the unconstrained vector the optimizer sees; `values(u)` the physical values (n,),
    `state(values)` the State with them in place."""

    base: State
    groups: tuple[Group, ...]

    @property
    def size(self) -> int:
        return sum(g.size for g in self.groups)

    def labels(self) -> list[str]:
        """One name per component of the value vector."""
        return [label for g in self.groups for label in g.labels()]

    def slices(self):
        """(group, slice of the value vector) per group."""
        start = 0
        for g in self.groups:
            yield g, slice(start, start + g.size)
            start += g.size

    def values(self, u: jax.Array | np.ndarray) -> jax.Array | np.ndarray:
        """(n,) physical values of `u` (n,): numpy for a numpy `u` (no device round trips)."""
        xp = np if isinstance(u, np.ndarray) else jnp
        return xp.concatenate([xp.atleast_1d(to_value(u[s], g.bound, xp))
                               for g, s in self.slices()])

    def state(self, values: jax.Array, base: State | None = None) -> State:
        """`base` (default: the starting state) with the physical `values` (n,) in place (a
        view's own light value where the view had none becomes its own)."""
        base = _owning(self.base if base is None else base, self.groups)
        wheres, leaves_ = [], []
        for g, s in self.slices():
            for p in g.paths:
                leaf = p.get(base)
                v = values[s].astype(leaf.dtype)
                wheres.append(p.where)
                leaves_.append(v.reshape(()) if leaf.ndim == 0 else leaf.at[:g.size].set(v))
        return eqx.tree_at(lambda s: tuple(w(s) for w in wheres), base, tuple(leaves_))

    def start_values(self, state: State | None = None) -> np.ndarray:
        """(n,) physical values of `state` (default: the starting state), the first path of
        each tie group."""
        state = self.base if state is None else state
        out = [np.atleast_1d(np.asarray(g.paths[0].get(state), np.float64))[:g.size]
               for g in self.groups]
        return np.concatenate(out) if out else np.zeros(0)

    def u_of(self, values: np.ndarray) -> np.ndarray:
        """The unconstrained vector of physical `values` (n,) (the reflection is the identity
        inside its interval)."""
        return np.concatenate([np.atleast_1d(to_u(values[s], g.bound)) for g, s in self.slices()])

    def bounds(self) -> list[tuple[float, float]]:
        """(lo, hi) per component of the value vector."""
        return [bounds_of(g.bound) for g in self.groups for _ in range(g.size)]


def _owning(state: State, groups) -> State:
    """`state` with every view light value of `groups` among its view's own values (the value
    the view shows, the scene's, where it had none)."""
    missing = [p for g in groups for p in g.paths
               if p.kind == "view_light" and p.name not in p.owner_of(state)]
    if not missing:
        return state
    views = list(state.views)
    for p in missing:
        i, k = p.owner
        lights = list(views[i].lights)
        lights[k] = {**lights[k], p.name: p.get(state)}
        views[i] = eqx.tree_at(lambda v: v.lights, views[i], tuple(lights))
    return eqx.tree_at(lambda s: s.views, state, tuple(views))


def select(state: State, free: list[str], tie: list[str] = (),
           held: frozenset = frozenset()) -> Params:
    """Free every path matching a `free` pattern; each `tie` pattern's matches share one value.
    held: views held out of the fit; their own values are not fitted (no rows read them), but
    a tie that reaches them sets them too (one exposure for every view)."""
    tied = {}
    for pattern in tie:
        for group in _ties(state, pattern):
            for p in group:
                if p in tied:
                    raise ParamError(f"{p} is tied by two --tie patterns")
                tied[p] = group
    chosen = list(dict.fromkeys(p for pattern in free for p in match(state, pattern)
                                if view_of(p) not in held))
    chosen += [p for group in dict.fromkeys(tied.values()) for p in group if p not in chosen]
    groups, seen = [], set()
    for p in chosen:
        if p in seen:
            continue
        members = tied.get(p, (p,))
        seen.update(members)
        for m in members:
            _check_free(m, state)
        groups.append(Group(members))
    if not groups:
        raise ParamError("no free parameters: give --free PATTERN (e.g. 'materials.*.diffuse')")
    return Params(state, tuple(groups))


def _ties(state: State, pattern: str) -> list[tuple[ParamPath, ...]]:
    """The groups of one tie pattern: all its matches, or, with a parenthesised segment, one
    group per name or index there (calib.problem.paths.Pattern.key). A group holds values of
    one field, or colors of one kind of owner (`materials.wood.{ambient,diffuse}`: one
    albedo); anything else is refused."""
    pat = Pattern(pattern)
    groups: dict[tuple, list[ParamPath]] = {}
    for p in match(state, pattern):
        groups.setdefault(pat.key(p), []).append(p)
    for group in groups.values():
        kinds = {(p.kind, p.name) for p in group}
        same = len({p.field for p in group}) == 1
        colors = (len({p.kind for p in group}) == 1 and all(p.field.is_color for p in group)
                  and len({(p.field.fitted, p.field.bound) for p in group}) == 1)
        if not (same or colors):
            raise ParamError(f"--tie {pattern!r} matches different kinds of value "
                             f"{sorted(f'{k}.{n}' for k, n in kinds)}; a tie shares one value "
                             "of one field, or one color of one kind of owner (materials."
                             "wood.{ambient,diffuse})")
    return [tuple(g) for g in groups.values()]


def _check_free(p: ParamPath, state: State) -> None:
    """A value at its field's discrete special value (spot cutoff 180: no spot) cannot be
    fitted: the fit would move it into the continuous range and change what the light is."""
    f = p.field
    if f.special is not None and np.any(np.asarray(p.get(state)) == f.special):
        raise ParamError(f"{p} = {f.special:g} means no spot at all, not an angle; a fit moves "
                         f"it within [{f.lo:g}, {f.hi:g}] and would make the light a spot. "
                         f"Give it a start value in that range to fit it, or do not free it")


def thesis_prior(scene) -> State:
    """The scene's state with the thesis' constants where it has them: materials named like a
    thesis preset (masonry, concrete, aluminum, wood, steel), the rig, the light model's
    ambient; a fit can be pulled toward it (`setup(prior=...)`) to fix a gauge."""
    from ..tables.presets import (THESIS_MATERIALS, light_model_preset, material_preset,
                                  rig_preset)

    state = make_state(scene)
    mats = {n: (material_preset(n) if n in THESIS_MATERIALS else m)
            for n, m in state.lighting.materials.items()}
    lm = eqx.tree_at(lambda m: m.ambient, state.lighting.light_model,
                     light_model_preset("thesis").ambient)
    lighting = Lighting(state.lighting.lights, mats, lm)
    rig = state.rig
    if rig is not None:
        r = rig_preset("thesis")
        rig = eqx.tree_at(lambda x: (x.ambient, x.diffuse, x.specular, x.factors),
                          rig, (r.ambient, r.diffuse, r.specular, r.factors))
    return State(lighting, rig, state.views, state.first_light)
