"""The results: what a fit can and cannot tell, and the record it leaves.

- `images`: the fitted images, computed once per fit;
- `errors`: image errors a person would judge by (RMSE, CIEDE2000, SSIM, saturation);
- `diagnosis`: identifiability (gauges, values with no effect, flat profiles), standard
  errors and intervals;
- `outliers`: the pixels no lighting explains, and the fit without them;
- `nuisance`: held-out views scored again with their own nuisance values (exposure, light)
  fitted, the shared values held;
- `lossy`: intervals for JPEG targets, by running the codec again at the fit;
- `record`: REPORT.json and the fitted scene's `[fit]` table, written and read;
- `plots`: target | fit | residual, and the cost per evaluation;
- `comparison`: per view, the target as the fit compares it, the fit and their ΔE00.
"""

from .._lazy import lazy

__all__ = ["Diagnosis", "Nuisance", "Outliers", "diagnose", "find", "fit_nuisance",
           "fitted_images", "holdout_shots", "image_errors", "nuisance_paths", "refit",
           "summary", "view_image"]
lazy(__name__, {**dict.fromkeys(("Diagnosis", "diagnose"), ".diagnosis"),
                **dict.fromkeys(("image_errors", "summary"), ".errors"),
                **dict.fromkeys(("fitted_images", "holdout_shots", "view_image"), ".images"),
                **dict.fromkeys(("Nuisance", "fit_nuisance", "nuisance_paths"), ".nuisance"),
                **dict.fromkeys(("Outliers", "find", "refit"), ".outliers")})
