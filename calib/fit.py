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

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from model.lighting import generic_key, lighting_key
from model.render import prepare
from model.scene import Scene, resolve_lighting

from .io import read_image
from .params import Params, State, field_of, make_state, select
from .residual import LOSSES, ViewData, full_rows, prepare_view, reduced_rows


def _in_dtype_of(state, y):
    """`state` with its float scalars in the dtype of y: optimistix starts some as
    `jnp.array(1.0)`, float64 under jax_enable_x64, which breaks float32 LM and Dogleg fits."""
    dtype = jax.tree_util.tree_leaves(y)[0].dtype
    return jax.tree_util.tree_map(
        lambda a: a.astype(dtype) if isinstance(a, jax.Array) and a.ndim == 0
        and jnp.issubdtype(a.dtype, jnp.floating) else a, state)


class _TrustRegion(optx.ClassicalTrustRegion):
    def init(self, y, f_info_struct):
        return _in_dtype_of(super().init(y, f_info_struct), y)


class _DoglegDescent(optx.DoglegDescent):
    def init(self, y, f_info_struct):
        return _in_dtype_of(super().init(y, f_info_struct), y)


def _lm(rtol, atol):
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol, linear_solver=lx.Normal(lx.Cholesky()))
    return eqx.tree_at(lambda s: s.search, solver, _TrustRegion())


def _dogleg(rtol, atol):
    solver = optx.Dogleg(rtol=rtol, atol=atol)
    return eqx.tree_at(lambda s: (s.search, s.descent), solver,
                       (_TrustRegion(), _DoglegDescent(linear_solver=lx.Normal(lx.SVD()))))


SOLVERS = {
    # LM's damped system JᵀJ + λI is positive definite: the normal equations by Cholesky are
    # ~15x faster per step than optimistix's default QR of [J; √λ I] (docs/benchmarks.md).
    # Gauss-Newton's and the Dogleg's undamped JᵀJ may be singular (gauges): an SVD of the
    # normal equations (pseudo-inverse), still several times faster than jaxlib's tall QR,
    # whose OpenBLAS threads oversubscribe a loaded CPU.
    "lm": _lm,
    "gn": lambda rtol, atol: optx.GaussNewton(rtol=rtol, atol=atol,
                                              linear_solver=lx.Normal(lx.SVD())),
    "dogleg": _dogleg,
    "bfgs": lambda rtol, atol: optx.BFGS(rtol=rtol, atol=atol),
}
SATURATED_WARN, SATURATED_ERROR = 0.5, 0.98


class FitError(ValueError):
    """Fitting cannot start: bad targets or masks, or nothing to fit."""


class FitWarning(UserWarning):
    """Fitting goes on, but the result deserves a look (e.g. many saturated pixels)."""


@dataclass(frozen=True)
class Config:
    """The static part of a fit (hashable): what is free and how the residual is formed."""

    groups: tuple
    loss: str
    reduce: bool
    dtype: str


def rows(config: Config, values: jax.Array, data) -> jax.Array:
    """The residual vector for physical `values` (n,); data = (views, base State, prior)."""
    views, base, prior = data
    dtype = jnp.dtype(config.dtype)
    state = Params(base, config.groups).state(values)
    parts = [reduced_rows(v, state, dtype) if config.reduce else
             full_rows(v, state, dtype, config.loss) for v in views]
    if prior is not None:
        mean, sw = prior
        parts.append(sw * (values - mean))
    return jnp.concatenate(parts)


_rows_jit = jax.jit(rows, static_argnums=0)
_jacobian_jit = jax.jit(jax.jacfwd(rows, argnums=1), static_argnums=0)


def jacobian(problem: "Problem", values) -> np.ndarray:
    """(rows, n) Jacobian of the residual with respect to the physical values."""
    return np.asarray(_jacobian_jit(problem.config, jnp.asarray(values, problem.dtype),
                                    problem.data))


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

    @property
    def n_values(self) -> int:
        return sum(v.n_values for v in self.views)

    @property
    def config(self) -> Config:
        return Config(self.params.groups, self.loss, self.reduce, jnp.dtype(self.dtype).name)

    @property
    def data(self):
        """The arrays of the fit, passed to compiled code as arguments (not constants)."""
        prior = None if self.prior is None else tuple(jnp.asarray(a, self.dtype) for a in self.prior)
        return self.views, self.params.base, prior

    def residual(self, values) -> jax.Array:
        """The residual vector at physical `values` (for diagnostics outside the solver)."""
        return _rows_jit(self.config, jnp.asarray(values, self.dtype), self.data)

    def cost(self, values) -> float:
        """Σ r² of the full quadratic cost (reduction constants added back)."""
        r = np.asarray(self.residual(values))
        return float(r @ r + (sum(float(v.const) for v in self.views) if self.reduce else 0.0))

    def with_targets(self, targets) -> "Problem":
        """The same fit on other target images (per view, (H, W, 3)): only data changes, so a
        compiled solve is reused."""
        views = tuple(prepare_view(v.geometry, v.eye, v.center, v.key, np.asarray(t), c, v.weight)
                      for v, t, c in zip(self.views, targets, self.counted))
        return Problem(self.scene, self.params, views, tuple(map(np.asarray, targets)),
                       self.counted, self.loss, self.reduce, self.dtype, self.prior)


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
          generic: bool = False) -> Problem:
    """Prepare a fit of the paths matching `free` (and `tie`) of `scene` to its targets.

    targets/masks: per view, arrays or image paths (default: the views' target/mask files).
    reduce: the per-triangle reduction (default: on for loss "rgb", impossible otherwise).
    prior: a State whose values the fit is pulled toward with weight `prior_weight` (per
    component, in the units of the residual), to fix a gauge the images cannot fix.
    generic: shade with `generic_key` (every enabled light runs its spot, attenuation and
    highlight code) instead of the scene's specialized `lighting_key`: the same images, to
    measure what specialization saves."""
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
                   reduce, dtype, prior_pair)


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


_COMPILED: dict = {}
_PROGRESS: list = []


def _report_progress(cost) -> None:
    if _PROGRESS:
        _PROGRESS[-1](float(cost))


def _runner(config: Config, solver: str, max_steps: int, rtol: float, atol: float,
            progress: bool):
    def fn(x, args):
        data, scale = args
        r = rows(config, Params(data[1], config.groups).values(x * scale), data)
        if progress:
            jax.debug.callback(_report_progress, jnp.sum(r * r))
        return r

    opt = SOLVERS[solver](rtol, atol)

    def run(x, args):
        sol = optx.least_squares(fn, opt, x, args=args, max_steps=max_steps, throw=False)
        return sol.value * args[1], sol.result, sol.stats["num_steps"]

    return jax.jit(run)


def solve(problem: Problem, solver: str = "lm", max_steps: int = 200, rtol: float = 1e-6,
          atol: float = 1e-8, start=None, progress=None) -> FitResult:
    """Run the fit. `start`: physical start values (default: the scene's); `progress`: a
    callable receiving the cost at every residual evaluation (e.g. to update a progress bar).

    The compiled solve is kept per static configuration and argument shapes: fitting other
    targets of the same scene (`Problem.with_targets`) compiles nothing (compile_s = 0)."""
    if solver not in SOLVERS:
        raise FitError(f"solver {solver!r}; valid: {', '.join(SOLVERS)}")
    params, dtype = problem.params, problem.dtype
    u0 = jnp.asarray(params.u_of(params.start_values() if start is None else
                                 np.asarray(start, np.float64)), dtype)
    data = problem.data
    scale = _column_scale(problem, u0)
    args = (data, scale)
    x0 = u0 / scale
    leaves, treedef = jax.tree_util.tree_flatten((x0, args))
    key = (problem.config, solver, max_steps, rtol, atol, progress is not None, treedef,
           tuple((np.shape(x), jnp.result_type(x).name) for x in leaves))
    t0 = time.perf_counter()
    if key not in _COMPILED:
        _COMPILED[key] = _runner(*key[:6]).lower(x0, args).compile()
    t1 = time.perf_counter()
    history = []
    if progress is not None:
        _PROGRESS.append(lambda c: (history.append(c), progress(c)))
    try:
        u, result, steps = _COMPILED[key](x0, args)
        jax.block_until_ready(u)
    finally:
        if progress is not None:
            _PROGRESS.pop()
    t2 = time.perf_counter()
    values = np.asarray(params.values(u))
    ok = result == optx.RESULTS.successful
    status = "successful" if bool(ok) else _result_name(result)
    return FitResult(problem, values, params.state(jnp.asarray(values, dtype)), status, bool(ok),
                     int(steps), t1 - t0, t2 - t1, problem.cost(values),
                     problem.cost(params.values(u0)), solver, history)


def _column_scale(problem: Problem, u0: jax.Array) -> jax.Array:
    """Marquardt's scaling: the solver works on x = u / scale with the columns of ∂r/∂x of
    unit norm at the start, so its damping treats a shininess and a color alike."""
    params = problem.params
    dvdu = jax.jvp(params.values, (u0,), (jnp.ones_like(u0),))[1]  # values are elementwise in u
    norms = np.linalg.norm(jacobian(problem, params.values(u0)), axis=0) * np.abs(np.asarray(dvdu))
    ok = norms > 1e-12 * max(norms.max(), 1e-300)
    return jnp.asarray(np.where(ok, 1.0 / np.where(ok, norms, 1.0), 1.0), problem.dtype)


def _result_name(result) -> str:
    for name in ("max_steps_reached", "nonlinear_divergence", "singular",
                 "nonlinear_max_steps_reached"):
        if hasattr(optx.RESULTS, name) and result == getattr(optx.RESULTS, name):
            return name
    return "failed"
