"""What a sweep fits: one job per scene file, each with its name in OUTDIR and its key.

    jobs = plan(["a/scene.toml", "b/scene.toml", "c.toml"], options)
    [j.name for j in jobs]     # ["a", "b", "c"]: OUTDIR/a.fitted.toml, ...

Names. A scene is named by its file's stem. Where several scenes share a stem (the reference
folders are all `scene.toml`), each of them is named by its parent folders instead, as many of
them as tell those scenes apart, outermost first and joined by `-` (`refs/a/scene.toml` and
`refs/b/scene.toml` are `a` and `b`; `x/a/scene.toml` and `y/a/scene.toml` are `x-a` and
`y-a`). A name that still collides (the same file named twice, or a scene whose stem is
another's folder name) is refused before anything runs.

Keys. A job's key hashes what decides its fit: the toolkit's version, the fit options, and the
bytes of the scene file and of every file it reads (meshes, targets, masks) and of --target.
A finished fit whose key is unchanged is not fitted again.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

from .. import __version__


class SweepError(ValueError):
    """A sweep that cannot start (a missing scene file, names that collide, an OUTDIR of
    another sweep, an engine that cannot be reached): one line, and nothing has run."""


@dataclass(frozen=True)
class Job:
    """One fit of a sweep: the scene file (absolute), its `name` in OUTDIR and its `key`."""

    name: str
    scene: Path
    key: str


def names(scenes: list[Path]) -> list[str]:
    """Each scene's name in OUTDIR (see the module docstring); SweepError where two scenes
    cannot be told apart."""
    resolved = [p.resolve() for p in scenes]
    seen = {}
    for given, path in zip(scenes, resolved):
        if path in seen:
            raise SweepError(f"{given}: named twice (also as {seen[path]}); give each scene once")
        seen[path] = given
    stems = [p.stem for p in resolved]
    out = list(stems)
    for stem in set(stems):
        same = [i for i, s in enumerate(stems) if s == stem]
        if len(same) < 2:
            continue
        folders = [resolved[i].parent.parts for i in same]
        for depth in range(1, max(len(f) for f in folders) + 1):
            tails = ["-".join(f[-depth:]) for f in folders]
            if len(set(tails)) == len(tails):
                break
        for i, tail in zip(same, tails):
            out[i] = tail or stem
    for i, name in enumerate(out):
        other = out.index(name)
        if other != i:
            raise SweepError(f"{scenes[i]} and {scenes[other]}: both would be named {name!r} in "
                             "OUTDIR; rename one of the files")
    return out


def _digest(h, label: str, path: Path) -> None:
    try:
        data = path.read_bytes()
    except OSError:
        data = b"(unreadable)"        # the fit itself says why, as that scene's error
    h.update(f"{label}\0{len(data)}\0".encode() + data)


def key(scene: Path, options: dict, target: Path | None) -> str:
    """The content key of one fit (see the module docstring). A scene that does not load is
    keyed by its own bytes: its fit fails, and says why."""
    from model import load_scene

    h = hashlib.sha256(f"calib-sweep-1\0{__version__}\0".encode())
    h.update(json.dumps(options, sort_keys=True).encode())
    try:
        inputs = load_scene(scene).inputs
    except Exception:  # noqa: BLE001  (any scene error: the fit reports it)
        inputs = (scene,)
    for p in inputs + ((target,) if target is not None else ()):
        _digest(h, os.path.relpath(Path(p).resolve(), scene.parent.resolve()), Path(p))
    return h.hexdigest()


def plan(scenes: list, options: dict, target: Path | None = None) -> list[Job]:
    """The jobs of a sweep over `scenes`; SweepError, before anything runs, where a scene file
    is missing or two cannot be told apart."""
    scenes = [Path(s) for s in scenes]
    for s in scenes:
        if not s.is_file():
            raise SweepError(f"{s}: no such scene file" if not s.exists() else
                             f"{s}: is not a file; give scene files (.toml)")
    if target is not None and not Path(target).is_file():
        raise SweepError(f"--target {target}: no such file")
    return [Job(name, s.resolve(), key(s.resolve(), options, target))
            for name, s in zip(names(scenes), scenes)]
