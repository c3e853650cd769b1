"""The residual's rows and their Jacobian at physical values, as compiled programs.

    r, J = linearize(problem, values)        # (rows,), (rows, n)
    rows(config(problem), values, data)      # traceable, with the grouped JVP rule

`Config` is a residual's static part: its Spec and the column groups of
calib.solve.jacobian, found once per problem (and once for all problems whose rows read the
same materials: fits of other targets of a scene).
"""

from __future__ import annotations

import hashlib
import weakref
from collections import OrderedDict
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..problem.residual import Spec
from ..problem.residual import rows as plain_rows
from .jacobian import (coloring, columns, expand, grouped, selection, touches, unit_materials,
                       units)
from .programs import ahead, compiled

@dataclass(frozen=True)
class Config:
    """The static part of a solve's residual (hashable): the residual's Spec and
    calib.solve.jacobian's column groups (touch, colors, classes; colors None: plain
    forward mode)."""

    spec: Spec
    touch: tuple = ()
    colors: tuple | None = None
    classes: tuple = ()


_CONFIGS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_BY_READS: OrderedDict = OrderedDict()   # (spec, grouped, what the rows read) -> Config
KEPT_CONFIGS = 64


def _reads(problem) -> str:
    """A digest of the material ids every residual unit of `problem` reads: problems that
    agree on it (the same scene and counted pixels, other targets) have one Config."""
    h = hashlib.sha256()
    for view in problem.views:
        ids, per = unit_materials(view, problem.reduce)
        ids = np.ascontiguousarray(ids)
        h.update(repr((view.geometry.material_names, ids.shape, ids.dtype.str, per)).encode())
        h.update(ids.tobytes())
    return h.hexdigest()


def config(problem) -> Config:
    """The Config of `problem` (its column groups are found once per problem, and once for
    all problems whose rows read the same materials: fits of other targets of a scene)."""
    if problem not in _CONFIGS:
        key = (problem.spec, problem.grouped, _reads(problem))
        found = _BY_READS.get(key)
        if found is None:
            touch = touches(problem.params)
            colors, classes = coloring(touch, problem.views, problem.reduce)
            found = Config(problem.spec, touch, colors if problem.grouped else None, classes)
            _BY_READS[key] = found
            while len(_BY_READS) > KEPT_CONFIGS:
                _BY_READS.popitem(last=False)
        _CONFIGS[problem] = found
    return _CONFIGS[problem]


def rows(config: Config, values: jax.Array, data, structure=None) -> jax.Array:
    """The residual vector for physical `values` (n,); data = (batches of views, base State,
    prior) (calib.problem.Problem.data).
    Its derivatives come from config.colors' grouped tangents where set; structure:
    `structure_of(config, data)` computed once by the caller (a solve, outside its loop), else
    computed where a derivative needs it."""
    fn = lambda v: plain_rows(config.spec, v, data)
    if config.colors is None:
        return fn(values)
    return grouped(fn, config.colors, _lazy(config, data, structure))(values)


def structure_of(config: Config, data) -> tuple:
    """(Units, P (classes, groups, n)) of calib.solve.jacobian."""
    batches, _, prior = data
    n_prior = 0 if prior is None else len(prior[0])
    P = selection(config.touch, config.colors, config.classes, n_prior)
    return units(config.classes, batches, config.spec.reduce, n_prior), P


def _lazy(config: Config, data, structure):
    """() -> structure, computing `structure_of` only when called, where none was given."""
    return (lambda: structure_of(config, data)) if structure is None else (lambda: structure)


def linearized_rows(config: Config, values: jax.Array, data, structure=None) -> tuple:
    """(rows (rows,), ∂rows/∂values (rows, n)) by forward mode (n is small, rows large): from
    the grouped columns where config.colors is set (structure as in `rows`)."""
    fn = lambda v: plain_rows(config.spec, v, data)
    if config.colors is None:
        return columns(fn, tuple(range(values.shape[0])), values)
    return expand(fn, config.colors, _lazy(config, data, structure), values)


def jacobian_rows(config: Config, values: jax.Array, data, structure=None) -> jax.Array:
    """(rows, n) ∂rows/∂values (see `linearized_rows`)."""
    return linearized_rows(config, values, data, structure)[1]


def linearize_ahead(problem) -> None:
    """Start compiling `linearize`'s program for `problem` (calib.solve.programs.ahead)."""
    ahead(linearized_rows, config(problem), jnp.zeros(problem.params.size, problem.dtype),
          problem.data)


def linearize(problem, values) -> tuple[np.ndarray, np.ndarray]:
    """(the residual (rows,), its Jacobian (rows, n)) at physical `values`, one program."""
    x, data = jnp.asarray(values, problem.dtype), problem.data
    r, J = compiled(linearized_rows, config(problem), x, data)(x, data)
    return problem.live(np.asarray(r), np.asarray(J))


def jacobian(problem, values) -> np.ndarray:
    """(rows, n) Jacobian of the residual with respect to the physical values."""
    return linearize(problem, values)[1]
