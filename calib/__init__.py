"""Fitting OpenGL light and material constants to target images, and exporting them.

    from model import load_scene
    from calib import fit
    result = fit(load_scene("examples/thesis/fit.toml"))   # setup, start, solve, diagnose
    result.values, result.diagnosis.stderr, result.images

The stages, one package each: calib.problem (what is fitted to what), calib.solve (how),
calib.results (what the fit can tell, and its record), calib.tables (presets in, parameter
tables out, the fit record's files), calib.check (regression checks: `calib.compare`, and
`calib.testing`'s assertions). `calib.fit.fit` runs them in order; the `calib` command prints its result.
calib.batch fits many target sets of one scene in one program (`calib.fit_many`); calib.joint
fits several scene files as one problem, sharing what they name alike (`calib.fit_joint`).
"""

__version__ = "0.2.0"

from ._lazy import lazy  # noqa: E402

# imported on first use (calib._lazy): `calib --help` imports none of jax, scipy, matplotlib;
# calib.testing is a submodule, imported on first use too
_EXPORTS = {
    **dict.fromkeys(("Comparison", "compare"), ".check"),
    **dict.fromkeys(("Fit", "fit"), ".fit"),
    "fit_many": ".batch",
    **dict.fromkeys(("JointFit", "fit_joint"), ".joint"),
    **dict.fromkeys(("DEFAULT_FREE", "FitError", "FitWarning", "ParamError", "ParamPath",
                     "Params", "PathError", "Pattern", "Problem", "State", "all_paths",
                     "make_state", "match", "select", "setup"), ".problem"),
    "thesis_prior": ".problem.params",
    **dict.fromkeys(("Diagnosis", "diagnose"), ".results"),
    **dict.fromkeys(("Solution", "SolveError", "initial_values", "solve"), ".solve"),
}

__all__ = [
    "Comparison", "DEFAULT_FREE", "Diagnosis", "Fit", "FitError", "FitWarning", "JointFit",
    "ParamError", "ParamPath",
    "Params", "PathError", "Pattern", "Problem", "Solution", "SolveError", "State",
    "all_paths", "compare", "diagnose", "fit", "fit_joint", "fit_many", "initial_values", "make_state", "match", "select", "setup",
    "solve", "testing", "thesis_prior",
]
lazy(__name__, _EXPORTS)
