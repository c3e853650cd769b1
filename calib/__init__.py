"""Fitting OpenGL light and material constants to target images, and exporting them.

    from model import load_scene
    from calib import fit
    result = fit(load_scene("examples/thesis/fit.toml"))   # setup, start, solve, diagnose
    result.values, result.diagnosis.stderr, result.images

The stages, one package each: calib.problem (what is fitted to what), calib.solve (how),
calib.results (what the fit can tell, and its record), calib.tables (presets in, parameter
tables out, the fit record's files), calib.check (regression checks: `calib.compare`, and
`calib.testing`'s assertions). `calib.fit.fit` runs them in order; the `calib` command prints its result.
"""

__version__ = "0.2.0"

from .check import Comparison, compare  # noqa: E402
from .fit import Fit, fit  # noqa: E402
from .problem import (DEFAULT_FREE, FitError, FitWarning, ParamError, ParamPath, Params,  # noqa: E402
                      PathError, Pattern, Problem, State, all_paths, make_state, match, select,
                      setup)
from .problem.params import thesis_prior  # noqa: E402
from .results import Diagnosis, diagnose  # noqa: E402
from .solve import Solution, SolveError, initial_values, solve  # noqa: E402
from . import testing  # noqa: E402

__all__ = [
    "Comparison", "DEFAULT_FREE", "Diagnosis", "Fit", "FitError", "FitWarning", "ParamError", "ParamPath",
    "Params", "PathError", "Pattern", "Problem", "Solution", "SolveError", "State",
    "all_paths", "compare", "diagnose", "fit", "initial_values", "make_state", "match", "select", "setup",
    "solve", "testing", "thesis_prior",
]
