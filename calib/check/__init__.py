"""Regression checks on fitted values, and on the images they render.

- `compare`: the diff of two fits (FITTED.toml or REPORT.json), per component, with
  tolerances and Holm-corrected z-scores; renderings as text, JSON and JUnit (`formats`);
- `tolerances`: the tolerance file (path patterns -> atol, rtol);
- `provenance`: what else differs between two records (software, scene, options, targets);
- `images`: a rendered view against its expected image (ΔE00), the failing ones written out;
  `thresholds`: when a view fails;
- `subjects`: what a check renders: a scene, or each preset of a preset file on its
  reference scene;
- `rerun`: `calib check`: re-fit with a golden's options and compare, or score a scene (or a
  preset file) against its targets or stored images; `commands`: `calib diff` and
  `calib check`'s arguments;
- `plugin`: the pytest plugin (`calib_regression` fixture, `--calib-regen`).

calib.testing holds the assertions built on these.
"""

from .._lazy import lazy

# imported on first use (calib._lazy): `calib --help` adds these commands without jax
lazy(__name__, {**dict.fromkeys(("MODES", "Comparison", "Row", "compare"), ".compare"),
                "CheckError": ".errors",
                **dict.fromkeys(("DEFAULTS", "Tolerance", "Tolerances", "load_tolerances"),
                                ".tolerances")})

__all__ = ["DEFAULTS", "MODES", "CheckError", "Comparison", "Row", "Tolerance", "Tolerances",
           "compare", "load_tolerances"]
