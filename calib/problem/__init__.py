"""The problem: what a fit changes and what it is compared with.

- `paths`: parameter paths and patterns, the names of the values a fit can change;
- `params`: the State that holds those values, the free groups and their bounds;
- `targets`: target images (display or linear, exposure) and the pixels that count;
- `residual`: the residual between the model's pixels and the targets, and its exact
  per-triangle reduction;
- `color`: sRGB, CIELAB and CIEDE2000 in JAX, for the losses and the image errors;
- `problem`: `setup`, which prepares all of it once, and the `Problem` it returns.

Nothing here knows how a fit is solved (calib.solve) or reported (calib.results).
"""

from .._lazy import lazy

__all__ = ["DEFAULT_FREE", "FitError", "FitWarning", "ParamError", "ParamPath", "Params",
           "PathError", "Pattern", "Problem", "State", "Target", "ViewState", "all_paths",
           "make_state", "match", "select", "setup"]
lazy(__name__, {**dict.fromkeys(("DEFAULT_FREE", "ParamError", "Params", "State", "ViewState",
                                 "all_paths", "make_state", "match", "select"), ".params"),
                **dict.fromkeys(("ParamPath", "PathError", "Pattern"), ".paths"),
                **dict.fromkeys(("FitWarning", "Problem", "setup"), ".problem"),
                **dict.fromkeys(("FitError", "Target"), ".targets")})
