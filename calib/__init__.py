"""Fitting OpenGL light and material constants to target images, and exporting them.

    problem = setup(scene, free=["materials.*.diffuse"], targets=[image])
    result = solve(problem, start=initial_values(problem))
    diagnosis = diagnose(result)
"""

__version__ = "0.1.0"

from .diagnose import Diagnosis, diagnose  # noqa: E402
from .fit import FitError, FitResult, FitWarning, Problem, setup, solve  # noqa: E402
from .init import initial_values  # noqa: E402
from .params import ParamError, Params, State, make_state, match, paths, select  # noqa: E402
from .presets import thesis_prior  # noqa: E402

__all__ = [
    "Diagnosis", "FitError", "FitResult", "FitWarning", "ParamError", "Params", "Problem",
    "State", "diagnose", "initial_values", "make_state", "match", "paths", "select", "setup",
    "solve", "thesis_prior",
]
