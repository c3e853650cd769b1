"""A prepared fit: `setup` rasterizes every fitted view once and reduces its target to what the
residual reads; `Problem` holds that data and evaluates the residual and the cost.

    problem = setup(scene, free=["materials.*.diffuse"], targets=[image])
    problem.cost(problem.params.start_values())
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from model.budget import check_view
from model.lighting import generic_key, lighting_key
from model.render import prepare
from model.scene import Scene

from ..solve.programs import compiled
from .batch import stack
from .gauge import check_exposure_gauge
from .params import Params, State, make_state, select
from .residual import (LOSSES, Spec, ViewData, own_lighting, pixel_slots, prepare_view, rows,
                       slots_alike)
from .targets import FitError, Target, load_target

SATURATED_WARN, SATURATED_ERROR = 0.5, 0.98


class FitWarning(UserWarning):
    """Fitting goes on, but the result deserves a look (e.g. many saturated pixels)."""


@dataclass(frozen=True, eq=False)
class Problem:
    """A prepared fit. views: per fitted view, its data (pytrees); targets: per fitted view,
    its Target, kept on the host for image errors; view_ids: the scene's index of each fitted
    view (held-out views are not fitted); prior: (values (n,), √weights (n,)) or None;
    grouped: derivatives by column groups (calib.solve.jacobian) or plain forward mode."""

    scene: Scene
    params: Params
    views: tuple[ViewData, ...]
    targets: tuple[Target, ...]
    view_ids: tuple[int, ...]
    loss: str
    reduce: bool
    dtype: object
    prior: tuple[np.ndarray, np.ndarray] | None = None
    grouped: bool = True

    @property
    def n_values(self) -> int:
        return sum(v.n_values for v in self.views)

    @property
    def counted(self) -> tuple[np.ndarray, ...]:
        return tuple(t.counted for t in self.targets)

    @cached_property
    def spec(self) -> Spec:
        return Spec(self.params.groups, self.loss, self.reduce, jnp.dtype(self.dtype).name)

    @cached_property
    def data(self):
        """The arrays of the fit, passed to compiled code as arguments (not constants): the
        views stacked (calib.problem.batch), the base State, the prior."""
        prior = None if self.prior is None else tuple(jnp.asarray(a, self.dtype) for a in self.prior)
        views = tuple(v.reduced() if self.reduce else v.padded_pixels() for v in self.views)
        return stack(views), self.params.base, prior

    @cached_property
    def live_rows(self) -> np.ndarray | None:
        """(rows of `data`'s residual,) bool: the rows of counted pixels, not of the padding
        `ViewData.padded_pixels` adds (None where every row is: the reduced residual, whose
        padded slots are rows of zeros the diagnosis counts as triangles of no pixel)."""
        if self.reduce:
            return None
        live = [np.repeat(np.arange(pixel_slots(len(v.sel))) < len(v.sel), 3)
                for v in self.views]
        if self.prior is not None:
            live.append(np.ones(len(self.prior[0]), bool))
        return np.concatenate(live)

    def live(self, r: np.ndarray, *more: np.ndarray):
        """Arrays over `data`'s residual rows (first axis) cut to the live ones."""
        keep = self.live_rows
        out = tuple(x if keep is None else np.asarray(x)[keep] for x in (r, *more))
        return out if more else out[0]

    def residual(self, values) -> jax.Array:
        """The residual vector at physical `values` (for diagnostics outside the solver)."""
        x, data = jnp.asarray(values, self.dtype), self.data
        return self.live(np.asarray(compiled(rows, self.spec, x, data)(x, data)))

    def cost(self, values) -> float:
        """Σ r² of the full quadratic cost (reduction constants added back)."""
        r = np.asarray(self.residual(values))
        return float(r @ r) + self.const

    @property
    def const(self) -> float:
        """What the reduction leaves out of Σ r² (0 for the full residual)."""
        return sum(float(v.const) for v in self.views) if self.reduce else 0.0

    def exposure(self, i: int, state: State | None = None) -> float:
        """The exposure of fitted view i (of `state`, default the start)."""
        state = self.params.base if state is None else state
        return float(state.views[self.view_ids[i]].exposure)

    def with_targets(self, targets=None, counted=None) -> "Problem":
        """The same fit on other target images (per view, (H, W, 3) arrays in the views'
        encodings) or counting other pixels (per view, (H, W) bool): only data changes, so a
        compiled solve is reused (the reduced residual keeps its triangles; a full one changes
        length with the pixels)."""
        new = list(self.targets)
        for i, t in enumerate(new):
            if targets is not None:
                t = replace(t, values=np.asarray(targets[i], np.float64), source=None)
            if counted is not None:
                t = replace(t, counted=np.asarray(counted[i], bool))
            new[i] = t
        return self._prepared(new, keep_slots=self.reduce)

    def with_loaded(self, targets) -> "Problem":
        """The Problem `setup` gives for the same scene and options on other loaded targets
        (per fitted view, a Target as `load_target` returns it, with its own counted pixels):
        each view's statistics prepared again from its kept rasterization."""
        return self._prepared(list(targets), keep_slots=False)

    def _prepared(self, new: list, keep_slots: bool) -> "Problem":
        """The views prepared for the Targets `new`; keep_slots: the reduced rows keep this
        problem's triangles (zero rows where no counted pixel is left)."""
        views = slots_alike([prepare_view(v.geometry, v.eye, v.center, v.key, t, self.exposure(i),
                                          v.weight, v.index, v.linear is not None,
                                          np.unique(v.geometry.frags.tri[v.sel]) if keep_slots
                                          else None)
                             for i, (v, t) in enumerate(zip(self.views, new))])
        return replace(self, views=views, targets=tuple(new))


def generic_flags(params: Params, state: State) -> frozenset:
    """(light index, flag) pairs that free parameters keep general in the lighting key: a free
    value whose field names a part of the key (model.fields' `key`) keeps it for the lights it
    reaches (a light's own, also a view's own value of it, the rig's five, or every light for
    a material's)."""
    n_lights = state.first_light + len(state.lighting.lights)
    flags = set()
    for g in params.groups:
        for p in g.paths:
            flag = p.field.key
            if flag is None:
                continue
            light = p.gl_light(state.first_light)
            lights = [light] if light is not None else {
                "rig": range(state.first_light), "material": range(n_lights)}.get(p.kind, ())
            flags.update((i, flag) for i in lights)
    return frozenset(flags)


def setup(scene: Scene, free: list[str], tie: list[str] = (), targets=None, masks=None,
          loss: str = "rgb", reduce: bool | None = None, dtype=jnp.float64,
          prior: State | None = None, prior_weight: float = 1e-2,
          generic: bool = False, grouped: bool = True, state: State | None = None) -> Problem:
    """Prepare a fit of the paths matching `free` (and `tie`) of `scene` to its targets.

    targets/masks: per fitted view (the views not held out), arrays or image paths (default:
    the views' target/mask files). reduce: the per-triangle reduction (default: wherever it is
    exact: loss "rgb", Gouraud or flat shading, no fitted exposure). prior: a State whose
    values the fit is pulled toward with weight `prior_weight` (per component, in the units of
    the residual), to fix a gauge the images cannot fix. generic: shade with `generic_key`
    (every enabled light runs its spot, attenuation and highlight code) instead of the scene's
    specialized `lighting_key`: the same images, to measure what specialization saves.
    grouped=False: plain forward mode and optimistix's own LM step instead of column groups.
    state: the State the free values start from and every other value is held at (default:
    the scene's, make_state); e.g. a fit's state, to fit a held-out view's own values with the
    shared ones as fitted (calib.results.nuisance). Targets are displayed at its exposures."""
    if loss not in LOSSES:
        raise FitError(f"loss {loss!r}; valid: {', '.join(LOSSES)}")
    if not (np.isfinite(prior_weight) and prior_weight > 0):
        raise FitError(f"prior weight {prior_weight!r}: must be a finite number > 0")
    view_ids = tuple(i for i, v in enumerate(scene.views) if not v.holdout)
    if not view_ids:
        raise FitError(f"{scene.path or 'scene'}: every view is held out (holdout = true); "
                       "at least one view must be fitted")
    check_view(scene.width, scene.height, len(scene.mesh.triangles), "fit", len(view_ids),
               scene.path)
    state = make_state(scene) if state is None else state
    held = frozenset(i for i, v in enumerate(scene.views) if v.holdout)
    params = select(state, list(free), list(tie), held)
    exposed = {p.owner for g in params.groups for p in g.paths if p.kind == "view"}
    reduce = reduction([scene], loss, exposed, reduce)
    check_exposed(scene, exposed)
    keep = generic_flags(params, state)
    # weights are relative: scaled to mean 1 over the fitted views, so a one-view fit does not
    # depend on its weight (the stopping rules compare costs with absolute tolerances)
    mean_weight = float(np.mean([scene.views[i].weight for i in view_ids]))
    views, loaded, shown = prepare_views(scene, state, keep, exposed, targets, masks, generic,
                                         mean_weight)
    check_exposure_gauge(scene, state, params, shown)
    prior_pair = None
    if prior is not None:
        mean = Params(prior, params.groups).start_values()
        prior_pair = (mean, np.full(len(mean), np.sqrt(prior_weight)))
    return Problem(scene, params, slots_alike(views), tuple(loaded), view_ids, loss, reduce,
                   dtype, prior_pair, grouped)


def reduction(scenes: list, loss: str, exposed: set, reduce: bool | None) -> bool:
    """Whether a fit of `scenes` runs on the per-triangle reduction: `reduce` where given
    (FitError where it is not exact), else wherever it is exact (loss "rgb", Gouraud or flat
    shading, no fitted exposure: `exposed` holds the views whose is free)."""
    exact = loss == "rgb" and not exposed and all(s.shade_model != "phong" for s in scenes)
    if reduce and not exact:
        raise FitError("the per-triangle reduction is exact only for the quadratic loss 'rgb', "
                       "Gouraud or flat shading and fixed exposures; use the full residual")
    return exact if reduce is None else reduce


def check_exposed(scene: Scene, exposed: set, offset: int = 0) -> None:
    """FitError where a free exposure (`exposed`: view indices from `offset` on are the
    scene's) belongs to a view whose target is not linear."""
    for i in sorted(exposed):
        j = i - offset
        if 0 <= j < len(scene.views) and scene.views[j].encoding != "linear":
            raise FitError(f"{scene.path or 'scene'}: views[{j}].exposure is free but views[{j}]"
                           ".encoding is \"display\": an exposure applies to a linear target only")


def prepare_views(scene: Scene, state: State, keep: frozenset, exposed: set, targets=None,
                  masks=None, generic: bool = False, mean_weight: float = 1.0,
                  offset: int = 0) -> tuple[list, list, dict]:
    """(ViewData, Target) per fitted view of `scene`, rasterized and reduced, and {view index:
    the names of the materials its counted pixels show}. The views are `state`'s from
    `offset` on (a joint fit's state holds several scenes' views: calib.joint): view j of the
    scene is `state.views[offset + j]`, and `exposed` holds those indices. keep: the lighting
    key's flags kept general (`generic_flags`); weights are divided by `mean_weight`."""
    views, loaded, shown = [], [], {}
    fitted = [i for i, v in enumerate(scene.views) if not v.holdout]
    for k, j in enumerate(fitted):
        view, i = scene.views[j], offset + j
        given = lambda xs: None if xs is None or k >= len(xs) else xs[k]
        target = load_target(scene, j, given(targets), given(masks))
        cam = view.camera
        lighting = own_lighting(state, i, cam.eye, cam.center)   # the view's key is its own
        key = generic_key(lighting) if generic else lighting_key(lighting, keep)
        data = prepare_view(prepare(scene, j), cam.eye, cam.center, key, target,
                            float(state.views[i].exposure), view.weight / mean_weight, i,
                            i in exposed)
        shown[i] = check_prepared(scene, data, j, target.source or scene.path or "scene")
        views.append(data)
        loaded.append(target)
    return views, loaded, shown


def check_prepared(scene: Scene, data: ViewData, i: int, where) -> list[str]:
    """FitError where no counted pixel of fitted view i (prepared as `data`) shows the scene,
    and `check_saturation` of its counted target values (`where`: the target's file or the
    scene's); returns the names of the materials its counted pixels show (what
    `check_exposure_gauge` reads)."""
    if len(data.sel) == 0:
        raise FitError(f"{scene.path or 'scene'}: views[{i}]: no counted pixel shows the scene "
                       "(mask and geometry do not overlap)")
    check_saturation(np.asarray(data.target), i, where, stacklevel=5)
    tris = np.asarray(data.geometry.frags.tri)[np.asarray(data.sel)]
    return [scene.mesh.material_names[m]
            for m in np.unique(scene.mesh.triangle_material[np.unique(tris)])]


def saturated_fraction(y: np.ndarray) -> float:
    """The fraction of display values `y` (..., 3) at 0 or 1 (8-bit 0 or 255)."""
    y = np.asarray(y)
    return float(np.mean((y >= 254.5 / 255) | (y <= 0.5 / 255))) if y.size else 0.0


def check_saturation(y: np.ndarray, i: int, where, exposure: float | None = None,
                     stacklevel: int = 3) -> None:
    """FitError where the counted display values `y` (..., 3) of view i are all but
    saturated, a FitWarning where half are; `exposure`: the fitted one, where it moved."""
    saturated = saturated_fraction(y)
    at = "" if exposure is None else f" at the fitted exposure {exposure:.4g}"
    if saturated >= SATURATED_ERROR:
        raise FitError(f"{where}: views[{i}]: {saturated:.1%} of the target's channels on the "
                       f"scene are saturated (0 or 255){at}: clamped colors carry no "
                       "information")
    if saturated >= SATURATED_WARN:
        warnings.warn(f"{where}: views[{i}]: {saturated:.1%} of the target's channels are "
                      f"saturated{at}; those pixels constrain little", FitWarning,
                      stacklevel=stacklevel)
