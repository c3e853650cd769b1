"""The false-alarm rate of `calib diff` (docs/regression.md): how often a re-fit of the same
scene to targets with fresh noise of the same level is reported as drifted.

    python experiments/false_alarm.py [--trials 200] [--sigma 2]

The scene is tests/test_regression_fit.py's (examples/scenes/tiny.toml, its diffuse, specular
and shininess fitted from OpenGL's defaults, the per-triangle residual); the golden is the
fit to noise seed 0, each trial the fit to seed 1, 2, ...; targets are the true render with
Gaussian noise of SIGMA/255, quantized to 8 bits. Prints the fraction of trials that pass in
each mode, with the defaults (Holm α = 0.05, atol 2e-3, shininess rtol 1 %).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import tomli_w

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calib import compare, fit  # noqa: E402
from calib.testing import record_of  # noqa: E402
from examples.scenes import doc  # noqa: E402
from model import loads_scene, render  # noqa: E402

FREE = ["materials.paint.diffuse", "materials.paint.specular", "materials.paint.shininess"]


def main() -> None:
    a = argparse.ArgumentParser()
    a.add_argument("--trials", type=int, default=200)
    a.add_argument("--sigma", type=float, default=2.0, help="noise, in 8-bit steps")
    args = a.parse_args()
    truth = doc("tiny")
    clean = np.asarray(render(loads_scene(tomli_w.dumps(truth))), np.float64)
    start = doc("tiny")
    start["materials"]["paint"] = {"ambient": truth["materials"]["paint"]["ambient"]}
    scene = loads_scene(tomli_w.dumps(start))

    def refit(seed: int) -> dict:
        rng = np.random.default_rng(seed)
        target = np.rint(np.clip(clean + rng.normal(0, args.sigma / 255, clean.shape), 0, 1)
                         * 255) / 255
        return record_of(fit(scene, FREE, targets=[target], outliers=False, profile=False))

    golden = refit(0)
    passed, t0 = {m: 0 for m in ("both", "stats", "tolerance")}, time.perf_counter()
    for seed in range(1, args.trials + 1):
        new = refit(seed)
        for mode in passed:
            passed[mode] += compare(golden, new, mode=mode).ok
    wall = time.perf_counter() - t0
    for mode, n in passed.items():
        print(f"mode {mode:9s}: {n} of {args.trials} pass ({n / args.trials:.1%}); "
              f"false alarms {1 - n / args.trials:.1%}")
    print(f"{args.trials} re-fits in {wall:.1f} s (sigma {args.sigma}/255)")


if __name__ == "__main__":
    main()
