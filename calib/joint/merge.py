"""Several scene files as one State: what they share is one value, what is their own stays
theirs.

A joint fit's State holds the lights, the rig and the light model once (every file must set
them alike), the materials of every file by name (a name two files use is one material), and
the views of every file one after another: file k's view j is view `offsets[k] + j`.

    merged = merge(scenes)                  # Merged: state, offsets, conflicts
    merged.check(params)                    # JointError: a held value the files disagree on
    part_state(merged.state, scene, offset) # one file's State (its materials and views)
    part_params(params, scene, offset)      # the groups that reach it, its own indices
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem.params import Group, Params, State, all_paths, make_state
from ..problem.paths import ParamPath
from ..problem.targets import FitError
from model.state import Lighting


class JointError(FitError):
    """Scene files that cannot be fitted as one: they disagree on a value they share, or on a
    switch that decides what the lighting code is."""


@dataclass(frozen=True)
class Merged:
    """The joint State of `scenes`, where each file's views start (`offsets`), and per shared
    path the first disagreement between files: {str(path): (file a, value a, file b, value
    b)} (a free value may start differently in each file; a held one may not)."""

    scenes: tuple
    state: State
    offsets: tuple[int, ...]
    conflicts: dict

    def check(self, params: Params) -> list[str]:
        """JointError for a disagreement on a value `params` does not free; notes for the free
        ones (each starts from the first file's value)."""
        free = {str(p) for g in params.groups for p in g.paths}
        notes = []
        for path, (a, va, b, vb) in self.conflicts.items():
            where = f"{a} sets {path} = {_text(va)}, {b} sets {_text(vb)}"
            if path not in free:
                raise JointError(f"{where}: a joint fit shares one value of it; give both files "
                                 "the same value, or free it (--free)")
            notes.append(f"{where}; the fit starts from {a}'s")
        return notes

    def scene_of(self, view: int) -> int:
        """The file (index into `scenes`) that joint view `view` belongs to."""
        return int(np.searchsorted(np.asarray(self.offsets), view, side="right") - 1)


def _text(v) -> str:
    v = np.asarray(v, np.float64)
    return f"{float(v):g}" if v.ndim == 0 else "[" + ", ".join(f"{x:g}" for x in v) + "]"


def name_of(scene) -> str:
    """A file's name in messages and records: its path, or "scene" for one built in memory."""
    return str(scene.path) if scene.path is not None else "scene"


def _switches(state: State) -> tuple:
    """What decides the lighting code rather than a value: the lights' enabled and frame, the
    light model's local viewer and two-sided lighting, the rig's falloff and whether there is
    one, the number of lights."""
    lights = tuple((l.enabled, l.frame) for l in state.lighting.lights)
    model = state.lighting.light_model
    rig = None if state.rig is None else state.rig.falloff
    return (("lights", lights), ("light_model", (model.local_viewer, model.two_side)),
            ("rig", rig))


def merge(scenes) -> Merged:
    """The joint State of `scenes` (model.scene.Scene, two or more); JointError where they
    differ in a switch (what code lights them) or in whether they have a rig."""
    scenes = tuple(scenes)
    for scene in scenes[1:]:
        for what in ("shade_model", "framebuffer_srgb"):
            a, b = getattr(scenes[0], what), getattr(scene, what)
            if a != b:
                raise JointError(f"{name_of(scenes[0])} sets render.{what} = {a!r}, "
                                 f"{name_of(scene)} sets {b!r}: a joint fit's files are drawn "
                                 "one way (fit them apart, or draw them alike)")
    states = [make_state(s) for s in scenes]
    first = states[0]
    for scene, state in zip(scenes[1:], states[1:]):
        for (what, mine), (_, theirs) in zip(_switches(first), _switches(state)):
            if mine != theirs:
                raise JointError(f"{name_of(scenes[0])} and {name_of(scene)} differ in {what} "
                                 f"({mine} against {theirs}): a joint fit lights every file "
                                 "with one rig, one set of lights and one light model")
    materials = {}
    for state in states:
        for name, m in state.lighting.materials.items():
            materials.setdefault(name, m)
    lighting = Lighting(first.lighting.lights, materials, first.lighting.light_model)
    views = tuple(v for s in states for v in s.views)
    offsets = tuple(int(x) for x in np.cumsum([0] + [len(s.views) for s in states[:-1]]))
    joint = State(lighting, first.rig, views, first.first_light)
    conflicts = {}
    shared = [p for p in all_paths(joint) if p.kind not in ("view", "view_light")]
    for p in shared:
        holders = [k for k, s in enumerate(states)
                   if p.kind != "material" or p.owner in s.lighting.materials and
                   (not p.back or s.lighting.materials[p.owner].back is not None)]
        for k in holders[1:]:
            a, b = holders[0], k
            va, vb = np.asarray(p.get(states[a])), np.asarray(p.get(states[b]))
            if va.shape != vb.shape or not np.array_equal(va, vb):
                conflicts.setdefault(str(p), (name_of(scenes[a]), va, name_of(scenes[b]), vb))
    return Merged(scenes, joint, offsets, conflicts)


def part_state(state: State, scene, offset: int) -> State:
    """File `scene`'s part of a joint `state` (whose views from `offset` on are the file's):
    its own materials and views, the shared lights and rig."""
    mats = {n: state.lighting.materials[n] for n in scene.lighting.materials}
    lighting = Lighting(state.lighting.lights, mats, state.lighting.light_model)
    return State(lighting, state.rig, state.views[offset:offset + len(scene.views)],
                 state.first_light)


def local_path(p: ParamPath, offset: int) -> ParamPath:
    """`p` with a view index counted in its own file (joint index − offset)."""
    if p.kind == "view":
        return ParamPath(p.kind, p.owner - offset, p.name, back=p.back)
    if p.kind == "view_light":
        return ParamPath(p.kind, (p.owner[0] - offset, p.owner[1]), p.name, back=p.back)
    return p


def reaches(p: ParamPath, scene, offset: int) -> bool:
    """Whether joint path `p` is a value of file `scene` (views from `offset` on)."""
    if p.kind == "material":
        return p.owner in scene.lighting.materials
    if p.kind in ("view", "view_light"):
        view = p.owner if p.kind == "view" else p.owner[0]
        return offset <= view < offset + len(scene.views)
    return True


def part_params(params: Params, scene, offset: int) -> tuple[Params, np.ndarray]:
    """File `scene`'s Params of a joint fit's `params` (groups with a path in the file, its
    paths alone, view indices its own; the base its `part_state`), and the value-vector
    components of the joint they are (in order)."""
    groups, comps = [], []
    for g, s in params.slices():
        mine = tuple(local_path(p, offset) for p in g.paths if reaches(p, scene, offset))
        if mine:
            groups.append(Group(mine))
            comps.extend(range(s.start, s.stop))
    base = part_state(params.base, scene, offset)
    return Params(base, tuple(groups)), np.asarray(comps, int)

