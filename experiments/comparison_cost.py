"""The cost of the comparison picture (calib.results.comparison) on the main job, and the
docs' figure of it.

    python experiments/comparison_cost.py [--out docs/figures/thesis_comparison.png] [--repeat 3]

Fits examples/thesis/fit.toml as `calib fit` does (the default free values, the compile cache
of the command line), then draws the picture of the fit `--repeat` times in the same process,
printing the seconds of each: the first includes importing matplotlib and loading the ΔE00
program; the picture of the last draw is written to --out.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("docs/figures/thesis_comparison.png"))
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()

    from calib import fit
    from calib.problem.params import DEFAULT_FREE
    from calib.results.comparison import draw, from_fit
    from calib.solve.programs import use_cache
    from model import load_scene

    use_cache(os.environ.get("CALIB_CACHE") or str(Path.home() / ".cache" / "calib" / "jax"))
    t = time.perf_counter()
    result = fit(load_scene("examples/thesis/fit.toml"), DEFAULT_FREE)
    print(f"fit: {time.perf_counter() - t:.2f} s ({result.solution.status})")
    for k in range(args.repeat):
        t = time.perf_counter()
        draw(from_fit(result), args.out)
        print(f"comparison picture {k + 1}: {time.perf_counter() - t:.2f} s")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
