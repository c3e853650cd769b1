"""The members of a batch: their targets, masks and starts checked before anything runs, each
member's targets read and prepared on the scene's views as rasterized once.

    n = count(targets, starts)
    targets_m, masks_m = per_member(targets, n, "targets"), per_member(masks, n, "masks")
    check_sizes(scene, view_ids, targets_m, masks_m)       # FitError naming the member
    base = base_problem(scene, targets_m[0], masks_m[0], **setup_options)
    problem = problem_of(base, targets_m[m], masks_m[m], m)  # setup's Problem for member m

A member's targets are what `calib.fit`'s `targets` takes: per fitted view an (H, W, 3) array
or an image path (None, or fewer entries than views: the scene's own files for the rest).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..problem.gauge import check_exposure_gauge
from ..problem.problem import check_prepared, setup
from ..problem.targets import FitError, load_target
from ..solve import SolveError
from ..tables.io import image_size


def count(targets, starts) -> int:
    """The number of members: len(targets) or len(starts) (equal where both are given)."""
    if targets is None and starts is None:
        raise FitError("fit_many: give targets (a sequence over members, each per fitted "
                       "view an array or a path) or starts (an (N, n) array), or both")
    if isinstance(targets, (str, Path, np.ndarray)):
        raise FitError("fit_many: targets must be a sequence over members, each a sequence "
                       "over the fitted views (an array or a path per view), not one "
                       f"{type(targets).__name__}")
    n = len(targets) if targets is not None else len(np.asarray(starts, dtype=object))
    if targets is not None and starts is not None and len(starts) != n:
        raise FitError(f"fit_many: {n} target sets but {len(starts)} starts; give one start "
                       "per member")
    if n < 1:
        raise FitError("fit_many: no members (targets and starts are empty)")
    return n


def per_member(xs, n: int, name: str) -> list:
    """`xs` (None: the scene's files for every member) as a list of n members' entries."""
    if xs is None:
        return [None] * n
    xs = list(xs)
    if len(xs) != n:
        raise FitError(f"fit_many: {len(xs)} {name} for {n} members; give one per member")
    return xs


def _size(entry):
    """(width, height) of an array or image path (None where its header says nothing)."""
    if isinstance(entry, np.ndarray):
        return (entry.shape[1], entry.shape[0]) if entry.ndim >= 2 else None
    return image_size(entry)


def check_sizes(scene, view_ids: tuple, targets_m: list, masks_m: list) -> None:
    """FitError naming the member, the entry and the sizes where a member's target or mask
    (array or file header) differs from the scene's viewport, where a member is one array or
    path rather than one per view, or has more entries than fitted views."""
    want = (scene.width, scene.height)
    for name, xs in (("targets", targets_m), ("masks", masks_m)):
        for m, member in enumerate(xs):
            if member is None:
                continue
            if isinstance(member, (str, Path, np.ndarray)):
                raise FitError(f"{name}[{m}]: one {type(member).__name__}; give a sequence "
                               f"with one entry per fitted view ({len(view_ids)})")
            if len(member) > len(view_ids):
                raise FitError(f"{name}[{m}]: {len(member)} entries for {len(view_ids)} "
                               "fitted view(s)")
            for k, entry in enumerate(member):
                size = None if entry is None else _size(entry)
                if size is not None and size != want:
                    what = "array" if isinstance(entry, np.ndarray) else str(entry)
                    raise FitError(f"{name}[{m}][{k}] (views[{view_ids[k]}]): {what} of "
                                   f"{size[0]}x{size[1]} pixels; the scene's viewport is "
                                   f"{want[0]}x{want[1]}")


def check_starts(starts, n: int, size: int) -> np.ndarray | None:
    """The (n, size) physical start values, or None; SolveError naming a bad row."""
    if starts is None:
        return None
    x = np.asarray(starts, np.float64)
    if x.ndim != 2 or x.shape != (n, size):
        raise SolveError(f"starts: shape {x.shape}; expected ({n}, {size}): one row of "
                         "physical values per member, in the fit's value order")
    bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
    if len(bad):
        raise SolveError(f"starts[{bad[0]}]: non-finite values (NaN or inf)")
    return x


def _named(m: int, e: FitError) -> FitError:
    text = str(e)
    return FitError(text if text.startswith(f"targets[{m}]") else f"targets[{m}]: {text}")


def base_problem(scene, targets, masks, **options):
    """`setup` for the first member: its errors that come from its targets or masks (not
    from the options) name it."""
    try:
        return setup(scene, targets=targets, masks=masks, **options)
    except FitError as e:
        if targets is None and masks is None:
            raise
        # the options are checked before any target is read: where the scene's own targets
        # raise something else (or nothing), the member's raised this one
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                setup(scene, **options)
        except FitError as own:
            if str(own) == str(e):
                raise e from None
        raise _named(0, e) from None


def problem_of(base, targets, masks, m: int):
    """The Problem `setup` gives member m (targets, masks: its entries), from `base`'s views
    as rasterized: its targets read and checked, each view's statistics prepared; FitError
    naming the member."""
    if targets is None and masks is None:
        return base
    scene, given = base.scene, lambda xs, k: None if xs is None or k >= len(xs) else xs[k]
    try:
        loaded = [load_target(scene, i, given(targets, k), given(masks, k))
                  for k, i in enumerate(base.view_ids)]
        problem = base.with_loaded(loaded)
        where = lambda t: f"targets[{m}]: {t.source or scene.path or 'scene'}"
        shown = {i: check_prepared(scene, view, i, where(t))
                 for i, view, t in zip(base.view_ids, problem.views, loaded)}
        check_exposure_gauge(scene, base.params.base, base.params, shown)
    except FitError as e:
        raise _named(m, e) from None
    return problem
