"""The exposure gauge: a target-side gain fitted together with the colors that light a view.

A linear target is compared as sRGB(exposure · L). Near black the sRGB curve is a line
(12.92·x), so where the free values can scale every term of GL's lighting sum of a view to
zero, lowering the exposure and the colors together lowers the cost with them, down to 0 at a
black target and a black frame: display-value least squares has its minimum at the collapse,
not at the material (and it trades the gain against the colors everywhere else too). So
before anything is solved, `check_exposure_gauge` refuses such a free set and says what to
hold: the exposure, one of the colors, or a light.

GL's color of a vertex is a sum of products (the lighting equation): the emission, the light
model's ambient times the material's ambient, and per light its attenuation and spot factor
times (ambient·ambient + diffuse·diffuse·(N·L) + specular·specular·(N·H)^s). A term can vanish
when one of its factors is zero and held, or is free (colors are bounded below by 0, and an
attenuation is unbounded above). The view collapses when every term of every material it
shows can vanish.
"""

from __future__ import annotations

import numpy as np

from .params import Params, view_lights
from .targets import FitError

_ATTENUATION = ("constant_attenuation", "linear_attenuation", "quadratic_attenuation")


def _free_fields(params: Params) -> set:
    """{(kind, owner, field name, back)} of every free path."""
    return {(p.kind, p.owner, p.name, p.back) for g in params.groups for p in g.paths}


def _zero(color) -> bool:
    return not np.any(np.asarray(color)[:3])


def _light_factors(state, free, k: int, view: int):
    """(label, value, free) per colour field of GL light k in view `view` and whether its
    whole contribution can vanish through a free attenuation (the scene's value or the
    view's own)."""
    if k < state.first_light:                    # one of the rig's five
        rig = state.rig
        colors = {n: (f"rig.{n}", getattr(rig, n), ("rig", None, n, False) in free)
                  for n in ("ambient", "diffuse", "specular")}
        return colors, ("rig", None, "attenuation", False) in free
    j = k - state.first_light
    light = view_lights(state, view)[j]
    own = state.views[view].lights[j] if state.views else {}
    mine = lambda n: n in own or ("view_light", (view, j), n, False) in free
    is_free = lambda n: ("view_light", (view, j), n, False) in free or \
        (not mine(n) and ("light", k, n, False) in free)
    label = lambda n: f"views[{view}].lights[{j}].{n}" if mine(n) else f"lights[{k}].{n}"
    colors = {n: (label(n), getattr(light, n), is_free(n))
              for n in ("ambient", "diffuse", "specular")}
    return colors, any(is_free(a) for a in _ATTENUATION)


def collapsing_terms(state, params: Params, materials, view: int = 0) -> list[str] | None:
    """The free paths through which every lighting term of `materials` (names) can vanish in
    view `view`, or None where some term is held away from zero (the frame cannot go black)."""
    free, lm = _free_fields(params), state.lighting.light_model
    enabled = list(range(state.first_light if state.rig is not None else 0)) + \
        [state.first_light + j for j, l in enumerate(view_lights(state, view)) if l.enabled]
    through = set()

    def vanishes(factors) -> bool:
        """factors: (label, value, free) of one product; it vanishes through a held zero or
        a free factor (noted)."""
        if any(not f and _zero(v) for _, v, f in factors):
            return True
        chosen = [label for label, _, f in factors if f]
        through.update(chosen[:1])
        return bool(chosen)

    for name in materials:
        mat = state.lighting.materials[name]
        for back, m in ((False, mat), (True, mat.back)):
            if m is None or (back and not state.lighting.light_model.two_side):
                continue
            prefix = f"materials.{name}{'.back' if back else ''}"
            own = {n: (f"{prefix}.{n}", getattr(m, n), ("material", name, n, back) in free)
                   for n in ("ambient", "diffuse", "specular", "emission")}
            terms = [[own["emission"]],
                     [("light_model.ambient", lm.ambient,
                       ("light_model", None, "ambient", False) in free), own["ambient"]]]
            for k in enabled:
                colors, attenuated = _light_factors(state, free, k, view)
                if attenuated:
                    through.add(f"the attenuation of light {k}")
                    continue
                terms += [[colors[n], own[n]] for n in ("ambient", "diffuse", "specular")]
            if not all(vanishes(t) for t in terms):
                return None
    return sorted(through)


def check_exposure_gauge(scene, state, params: Params, view_materials: dict) -> None:
    """FitError where a free exposure of a fitted view can collapse with the colors toward
    black; view_materials: {scene view index: names of the materials its counted pixels show}."""
    exposed = sorted({p.owner for g in params.groups for p in g.paths if p.kind == "view"})
    name = scene.path or "scene"
    for i in exposed:
        if i not in view_materials:
            continue
        through = collapsing_terms(state, params, view_materials[i], i)
        if through is None:
            continue
        shown = ", ".join(through) if through else "held zero colors"
        lights = "rig.diffuse" if state.rig is not None else f"lights[{state.first_light}].diffuse"
        raise FitError(
            f"{name}: views[{i}].exposure is free together with every color that lights the "
            f"view ({shown}): in display values a gain on the target and the colors trade, "
            "and both shrink toward black with the cost (its minimum is a black frame on a "
            f"black target). Hold one of them: give views[{i}].exposure a value and do not free "
            f"it, or leave one diffuse color out of --free (it then sets the scale), or hold "
            f"a light ({lights})")
