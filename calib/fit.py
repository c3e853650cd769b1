"""Fitting free light and material constants to target images with optimistix.

    problem = setup(scene, free=["materials.*.diffuse"], targets=[image])   # once
    result  = solve(problem, solver="lm")                                   # compile + run

`setup` rasterizes every view once and reduces the targets to per-triangle statistics (for the
quadratic loss); `solve` jits one optimistix least-squares solve over the unconstrained vector
`u` of calib.params, compiling and running apart so both times are reported.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from model.lighting import generic_key, lighting_key
from model.render import prepare
from model.scene import Scene, resolve_lighting

from . import jacobian as grouping
from .aot import compiled
from .io import read_image
from .params import Params, State, field_of, make_state, select
from .residual import LOSSES, ViewData, full_rows, prepare_view, reduced_rows
from .solvers import SOLVERS, method


SATURATED_WARN, SATURATED_ERROR = 0.5, 0.98


class FitError(ValueError):
    """Fitting cannot start: bad targets or masks, or nothing to fit."""


class FitWarning(UserWarning):
    """Fitting goes on, but the result deserves a look (e.g. many saturated pixels)."""


@dataclass(frozen=True)
class Config:
    """The static part of a fit (hashable): what is free and how the residual is formed;
    touch/colors/classes: calib.jacobian's column groups (colors None: plain forward mode)."""

    groups: tuple
    loss: str
    reduce: bool
    dtype: str
    touch: tuple = ()
    colors: tuple | None = None
    classes: tuple = ()


def rows(config: Config, values: jax.Array, data, structure=None) -> jax.Array:
    """The residual vector for physical `values` (n,); data = (views, base State, prior).
    Its derivatives come from config.colors' grouped tangents (calib.jacobian) where set;
    structure: `_structure(config, data)` computed once by the caller (a solve, outside its
    loop), else computed where a derivative needs it."""
    if config.colors is None:
        return _rows(config, values, data)
    return grouping.grouped(lambda v: _rows(config, v, data), config.colors,
                            _lazy(config, data, structure))(values)


def _structure(config: Config, data) -> tuple:
    """(Units, P (classes, groups, n)) of calib.jacobian."""
    views, _, prior = data
    n_prior = 0 if prior is None else len(prior[0])
    P = grouping.selection(config.touch, config.colors, config.classes, n_prior)
    return grouping.units(config.classes, views, config.reduce, n_prior), P


def _lazy(config: Config, data, structure):
    """() -> structure, computing `_structure` only when called, where none was given."""
    return (lambda: _structure(config, data)) if structure is None else (lambda: structure)


def _rows(config: Config, values: jax.Array, data) -> jax.Array:
    views, base, prior = data
    dtype = jnp.dtype(config.dtype)
    state = Params(base, config.groups).state(values)
    parts = [reduced_rows(v, state, dtype) if config.reduce else
             full_rows(v, state, dtype, config.loss) for v in views]
    if prior is not None:
        mean, sw = prior
        parts.append(sw * (values - mean))
    return jnp.concatenate(parts)


def _jacobian(config: Config, values: jax.Array, data, structure=None) -> jax.Array:
    """(rows, n) ∂rows/∂values by forward mode (n is small, rows large): from the grouped
    columns where config.colors is set (structure as in `rows`)."""
    if config.colors is None:
        return jax.jacfwd(rows, argnums=1)(config, values, data)
    return grouping.expand(lambda v: _rows(config, v, data), config.colors,
                           _lazy(config, data, structure), values)


def jacobian(problem: "Problem", values) -> np.ndarray:
    """(rows, n) Jacobian of the residual with respect to the physical values."""
    x, data = jnp.asarray(values, problem.dtype), problem.data
    return np.asarray(compiled(_jacobian, problem.config, x, data)(x, data))


@dataclass(frozen=True, eq=False)
class Problem:
    """A prepared fit. views: per-view data (pytrees); targets/counted: (H, W, 3) / (H, W) per
    view, kept on the host for image errors; prior: (values (n,), √weights (n,)) or None."""

    scene: Scene
    params: Params
    views: tuple[ViewData, ...]
    targets: tuple[np.ndarray, ...]
    counted: tuple[np.ndarray, ...]
    loss: str
    reduce: bool
    dtype: object
    prior: tuple[np.ndarray, np.ndarray] | None = None
    grouped: bool = True

    @property
    def n_values(self) -> int:
        return sum(v.n_values for v in self.views)

    @cached_property
    def config(self) -> Config:
        touch = grouping.touches(self.params)
        colors, classes = grouping.coloring(touch, self.views, self.reduce)
        colors = colors if self.grouped else None
        return Config(self.params.groups, self.loss, self.reduce, jnp.dtype(self.dtype).name,
                      touch, colors, classes)

    @property
    def data(self):
        """The arrays of the fit, passed to compiled code as arguments (not constants)."""
        prior = None if self.prior is None else tuple(jnp.asarray(a, self.dtype) for a in self.prior)
        views = tuple(v.reduced() for v in self.views) if self.reduce else self.views
        return views, self.params.base, prior

    def residual(self, values) -> jax.Array:
        """The residual vector at physical `values` (for diagnostics outside the solver)."""
        x, data = jnp.asarray(values, self.dtype), self.data
        return compiled(rows, self.config, x, data)(x, data)

    def cost(self, values) -> float:
        """Σ r² of the full quadratic cost (reduction constants added back)."""
        r = np.asarray(self.residual(values))
        return float(r @ r) + self.const

    @property
    def const(self) -> float:
        """What the reduction leaves out of Σ r² (0 for the full residual)."""
        return sum(float(v.const) for v in self.views) if self.reduce else 0.0

    def with_targets(self, targets=None, counted=None) -> "Problem":
        """The same fit on other target images (per view, (H, W, 3)) or counting other pixels
        (per view, (H, W) bool): only data changes, so a compiled solve is reused (the
        reduced residual keeps its triangles; a full one changes length with the pixels)."""
        targets = tuple(map(np.asarray, targets)) if targets is not None else self.targets
        counted = tuple(map(np.asarray, counted)) if counted is not None else self.counted
        views = tuple(prepare_view(v.geometry, v.eye, v.center, v.key, t, c, v.weight,
                                   np.unique(v.geometry.frags.tri[v.sel]) if self.reduce else None)
                      for v, t, c in zip(self.views, targets, counted))
        return Problem(self.scene, self.params, views, targets, counted, self.loss, self.reduce,
                       self.dtype, self.prior, self.grouped)


def _generic(params: Params, state: State) -> frozenset:
    """(light index, flag) pairs that free parameters keep general in the state key."""
    n_rig = 5 if state.rig is not None else 0
    all_lights = range(n_rig + len(state.lighting.lights))
    flags = set()
    for g in params.groups:
        for p in g.paths:
            f = field_of(p)
            if p.startswith("lights["):
                i = int(p[7:p.index("]")])
                if f.startswith("spot_"):
                    flags.add((i, "spot"))
                elif f.endswith("_attenuation"):
                    flags.add((i, "attenuated"))
                elif f == "specular":
                    flags.add((i, "specular"))
            elif p.startswith("rig."):
                flag = {"specular": "specular", "view_scale": "attenuated",
                        "attenuation": "attenuated"}.get(f)
                flags.update((i, flag) for i in range(n_rig) if flag)
            elif p.startswith("materials.") and f in ("specular", "shininess"):
                flags.update((i, "specular") for i in all_lights)
    return frozenset(flags)


def _load_targets(scene: Scene, targets) -> list[np.ndarray]:
    out = []
    for i, view in enumerate(scene.views):
        t = targets[i] if targets is not None and i < len(targets) else view.target
        where = f"views[{i}].target" if len(scene.views) > 1 else "target"
        if t is None:
            raise FitError(f"{scene.path or 'scene'}: {where}: no target image; give --target "
                           "IMG.png or a [[views]] target")
        if isinstance(t, np.ndarray):
            t = np.asarray(t, np.float64)
            if t.shape != (scene.height, scene.width, 3):
                raise FitError(f"{where}: array of shape {t.shape}; expected "
                               f"({scene.height}, {scene.width}, 3)")
            if not np.all(np.isfinite(t)):
                raise FitError(f"{where}: holds non-finite values (NaN or inf)")
        else:
            try:
                t = read_image(t, scene.width, scene.height, "target")
            except ValueError as e:
                raise FitError(str(e)) from None
        out.append(t)
    return out


def _load_mask(scene: Scene, i: int, masks) -> np.ndarray | None:
    m = masks[i] if masks is not None and i < len(masks) else scene.views[i].mask
    if m is None:
        return None
    if not isinstance(m, np.ndarray):
        try:
            m = read_image(m, scene.width, scene.height, "mask").max(axis=-1)
        except ValueError as e:
            raise FitError(str(e)) from None
    m = np.asarray(m) > 0
    if not m.any():
        raise FitError(f"views[{i}].mask: the mask counts no pixel (every value is zero)")
    return m


def setup(scene: Scene, free: list[str], tie: list[str] = (), targets=None, masks=None,
          loss: str = "rgb", reduce: bool | None = None, dtype=jnp.float64,
          prior: State | None = None, prior_weight: float = 1e-2,
          generic: bool = False, grouped: bool = True) -> Problem:
    """Prepare a fit of the paths matching `free` (and `tie`) of `scene` to its targets.

    targets/masks: per view, arrays or image paths (default: the views' target/mask files).
    reduce: the per-triangle reduction (default: on for loss "rgb", impossible otherwise).
    prior: a State whose values the fit is pulled toward with weight `prior_weight` (per
    component, in the units of the residual), to fix a gauge the images cannot fix.
    generic: shade with `generic_key` (every enabled light runs its spot, attenuation and
    highlight code) instead of the scene's specialized `lighting_key`: the same images, to
    measure what specialization saves. grouped=False: plain forward mode and optimistix's own
    LM step instead of calib.jacobian's column groups (the same numbers; to measure them)."""
    if loss not in LOSSES:
        raise FitError(f"loss {loss!r}; valid: {', '.join(LOSSES)}")
    reduce = (loss == "rgb") if reduce is None else reduce
    if reduce and loss != "rgb":
        raise FitError(f"the per-triangle reduction is exact only for the quadratic loss 'rgb', "
                       f"not {loss!r}")
    state = make_state(scene)
    params = select(state, list(free), list(tie))
    keep = _generic(params, state)
    target_images = _load_targets(scene, targets)
    views, counted = [], []
    for i, view in enumerate(scene.views):
        geometry = prepare(scene, i)
        cam = view.camera
        lighting = resolve_lighting(state.lighting, state.rig, cam.eye, cam.center)
        key = generic_key(lighting) if generic else lighting_key(lighting, keep)
        mask = _load_mask(scene, i, masks)
        data = prepare_view(geometry, cam.eye, cam.center, key, target_images[i], mask,
                            view.weight)
        if len(data.sel) == 0:
            raise FitError(f"views[{i}]: no counted pixel shows the scene (mask and geometry "
                           "do not overlap)")
        y = data.target
        saturated = float(np.mean((y >= 254.5 / 255) | (y <= 0.5 / 255)))
        if saturated >= SATURATED_ERROR:
            raise FitError(f"views[{i}]: {saturated:.1%} of the target's channels on the scene "
                           "are saturated (0 or 255): clamped colors carry no information")
        if saturated >= SATURATED_WARN:
            warnings.warn(f"views[{i}]: {saturated:.1%} of the target's channels are saturated; "
                          "those pixels constrain little", FitWarning, stacklevel=2)
        views.append(data)
        counted.append(np.ones(target_images[i].shape[:2], bool) if mask is None else mask)
    prior_pair = None
    if prior is not None:
        mean = Params(prior, params.groups).start_values()
        prior_pair = (mean, np.full(len(mean), np.sqrt(prior_weight)))
    return Problem(scene, params, tuple(views), tuple(target_images), tuple(counted), loss,
                   reduce, dtype, prior_pair, grouped)


@dataclass
class FitResult:
    """values (n,) physical fitted values, in `problem.params` order; state: the fitted State."""

    problem: Problem
    values: np.ndarray
    state: State
    status: str
    success: bool
    steps: int
    compile_s: float
    run_s: float
    cost: float
    start_cost: float
    solver: str
    history: list = field(default_factory=list)


_PROGRESS: list = []
RESULT_NAMES = tuple(n for n in ("successful", "max_steps_reached", "nonlinear_divergence",
                                 "singular", "nonlinear_max_steps_reached")
                     if hasattr(optx.RESULTS, n))


def _report_progress(cost) -> None:
    if _PROGRESS:
        _PROGRESS[-1](float(cost))


def _fit_program(static: tuple, u0: jax.Array, data) -> tuple:
    """The whole solve as one program: Marquardt's column scaling at u0, the optimistix
    solve on x = u / scale, and the costs. Returns (u, result code (index into
    RESULT_NAMES; len = failed), steps, Σr² at the end, Σr² at the start)."""
    config, solver, max_steps, rtol, atol, progress = static
    params = Params(data[1], config.groups)
    # the rows' classes (from data only) once, not at every linearization inside the loop
    structure = None if config.colors is None else _structure(config, data)

    def rows_u(u):
        return rows(config, params.values(u), data, structure)

    # the solver then sees columns of unit norm at the start: its damping treats a shininess
    # and a color alike
    # (the values are elementwise in u: ∂rows/∂u = ∂rows/∂values · diag(∂values/∂u))
    dv_du = jax.jvp(params.values, (u0,), (jnp.ones_like(u0),))[1]
    norms = jnp.linalg.norm(_jacobian(config, params.values(u0), data, structure) * dv_du, axis=0)
    live = norms > 1e-12 * jnp.maximum(norms.max(), 1e-300)
    scale = jnp.where(live, 1.0 / jnp.where(live, norms, 1.0), 1.0).astype(u0.dtype)

    def fn(x, _):
        r = rows_u(x * scale)
        if progress:
            jax.debug.callback(_report_progress, jnp.sum(r * r))
        return r

    descent = None
    if solver == "lm" and structure is not None:  # LM's JᵀJ from the grouped columns
        unit, P = structure
        descent = grouping.GroupedDampedNewton(jnp.asarray(grouping.seeds(config.colors)),
                                               unit, jnp.asarray(P))
    sol = optx.least_squares(fn, method(solver, rtol, atol, descent), u0 / scale,
                             max_steps=max_steps, throw=False)
    u = sol.value * scale
    found = jnp.stack([sol.result == getattr(optx.RESULTS, n) for n in RESULT_NAMES])
    code = jnp.where(found.any(), jnp.argmax(found), len(RESULT_NAMES))
    cost = lambda u: jnp.sum(rows_u(u) ** 2)
    return u, code, sol.stats["num_steps"], cost(u), cost(u0)


def solve(problem: Problem, solver: str = "lm", max_steps: int = 200, rtol: float = 1e-6,
          atol: float = 1e-8, start=None, progress=None) -> FitResult:
    """Run the fit. `start`: physical start values (default: the scene's); `progress`: a
    callable receiving the cost at every residual evaluation (e.g. to update a progress bar).

    The compiled solve is kept per static configuration and argument shapes: fitting other
    targets of the same scene (`Problem.with_targets`) compiles nothing (compile_s = 0); with
    a cache folder (calib.aot) a later process neither traces nor compiles it."""
    if solver not in SOLVERS:
        raise FitError(f"solver {solver!r}; valid: {', '.join(SOLVERS)}")
    params, dtype = problem.params, problem.dtype
    u0 = jnp.asarray(params.u_of(params.start_values() if start is None else
                                 np.asarray(start, np.float64)), dtype)
    data = problem.data
    static = (problem.config, solver, max_steps, rtol, atol, progress is not None)
    t0 = time.perf_counter()
    program = compiled(_fit_program, static, u0, data, persist=progress is None)
    t1 = time.perf_counter()
    history = []
    if progress is not None:
        _PROGRESS.append(lambda c: (history.append(c), progress(c)))
    try:
        u, code, steps, cost, start_cost = jax.block_until_ready(program(u0, data))
    finally:
        if progress is not None:
            _PROGRESS.pop()
    t2 = time.perf_counter()
    values = params.values(np.asarray(u, np.float64))
    code = int(code)
    status = RESULT_NAMES[code] if code < len(RESULT_NAMES) else "failed"
    return FitResult(problem, values, state_of(params, values, dtype), status, code == 0,
                     int(steps), t1 - t0, t2 - t1, float(cost) + problem.const,
                     float(start_cost) + problem.const, solver, history)


def _state(groups: tuple, base: State, values: jax.Array) -> State:
    return Params(base, groups).state(values)


def state_of(params: Params, values, dtype) -> State:
    """The State with physical `values` (n,) in place (compiled: ~100 leaf updates; its
    output, a State, is no plain tuple, so it is not kept across processes)."""
    x = jnp.asarray(values, dtype)
    return compiled(_state, params.groups, params.base, x, persist=False)(params.base, x)
