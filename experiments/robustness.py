"""Fit robustness: from many random starts inside the bounds, do fits reach one optimum?

For each case a truth scene is rendered by the model in float64 and rounded to 8 bits (the
target a user saves); the fit starts from `n` random points inside `Params.bounds()` (colors
uniform in [0, 1], shininess uniform in [0, 128]) with no initialization scan, and all starts
are solved as one batch (calib.batch.solve_many: one compiled program over the members, the
same Problem from every start). A run reaches
"the" optimum when

    cost <= best · (1 + COST_RTOL)   and   |v − v_best| <= VALUE_TOL · max(1, |v_best|)  (all v)

with `best` the lowest cost of all runs. The cases:

- spot       two spheres under a spot light and an attenuated light, both materials' ambient
             and diffuse free (12 values): identifiable, nearly linear.
- highlight  one sphere with a visible highlight, its ambient, diffuse, specular and shininess
             free (10 values): identifiable, nonlinear in the shininess.
- spot-full  the spot scene with every material value free (20 values), the cool sphere's
             highlight faint: a weakly identified shininess in a larger problem.
- gauge      the spot scene with the materials' and the lights' diffuse free (12 values): NOT
             identifiable (light diffuse × material diffuse), the control case: most runs
             reach the best cost, but at values spread along the gauge, so the criterion
             must fail here.

    python experiments/robustness.py [--starts 100] [--cases spot highlight spot-full gauge]
        [--out docs/robustness.json] [--figure docs/figures/robustness.png]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np
import tomli_w

import model  # noqa: F401  (float64)
from calib import DEFAULT_FREE, Params, make_state, setup
from calib.batch import mapped
from calib.batch.solve import solve_many
from calib.solve import programs
from examples.scenes import at_defaults, doc
from model import loads_scene, render, to_uint8

ALL = list(DEFAULT_FREE)
SPOT, HIGHLIGHT = doc("spot"), doc("highlight")   # examples/scenes/*.toml
COST_RTOL = 1e-6
VALUE_TOL = 1e-3

CASES = {
    "spot": (SPOT, ["materials.*.ambient", "materials.*.diffuse"]),
    "highlight": (HIGHLIGHT, ALL),
    "spot-full": (SPOT, ALL),
    "gauge": (SPOT, ["materials.*.diffuse", "lights[*].diffuse"]),
}


def with_size(doc: dict, width: int, height: int) -> dict:
    return {**doc, "viewport": {"width": width, "height": height}}


def make_problem(doc: dict, free: list[str], quantize: bool = True):
    """(problem, true values): the truth rendered in float64 (rounded to 8 bits if
    `quantize`), the fit set up on the scene with the free fields at GL defaults."""
    truth = loads_scene(tomli_w.dumps(doc))
    img = render(truth, dtype=np.float64)
    target = to_uint8(img) / 255.0 if quantize else np.asarray(img, np.float64)
    fields = sorted({p.rsplit(".", 1)[1] for p in free if p.startswith("materials.")})
    problem = setup(at_defaults(truth, fields), free, targets=[target])
    true = Params(make_state(truth), problem.params.groups).start_values()
    return problem, true


def random_starts(problem, n: int, seed: int = 0) -> np.ndarray:
    """(n, p) physical start values drawn uniformly inside `problem.params.bounds()`."""
    b = np.array(problem.params.bounds(), float)
    if not np.all(np.isfinite(b)):
        raise ValueError("random starts need finite bounds for every free value")
    return np.random.default_rng(seed).uniform(b[:, 0], b[:, 1], size=(n, len(b)))


def run_starts(problem, starts: np.ndarray) -> dict:
    """Fit from every row of `starts`, all in one batch; values (n, p), costs, status, steps,
    seconds (each run's share of the batch's) and how many programs the batch compiled (one
    at most)."""
    cached = programs.count(mapped._program)      # batch programs compiled so far
    runs = solve_many([problem] * len(starts), list(starts))
    return {"values": np.array([r.values for r in runs]),
            "cost": np.array([r.cost for r in runs]),
            "status": [r.status for r in runs], "steps": [r.steps for r in runs],
            "seconds": [r.compile_s + r.run_s for r in runs],
            "compile_s": sum(r.compile_s for r in runs),
            "compiles": programs.count(mapped._program) - cached}


def same_optimum(values: np.ndarray, costs: np.ndarray, cost_rtol: float = COST_RTOL,
                 value_tol: float = VALUE_TOL) -> tuple[np.ndarray, np.ndarray]:
    """(mask (n,) of runs at the best run's optimum, the best run's values)."""
    best = int(np.argmin(costs))
    vb = values[best]
    close_cost = costs <= costs[best] * (1 + cost_rtol) + 1e-15
    close_values = np.all(np.abs(values - vb) <= value_tol * np.maximum(1.0, np.abs(vb)), axis=1)
    return close_cost & close_values, vb


def study(name: str, n: int, seed: int = 0, size=None) -> dict:
    doc, free = CASES[name]
    if size is not None:
        doc = with_size(doc, *size)
    t0 = time.perf_counter()
    problem, true = make_problem(doc, free)
    setup_s = time.perf_counter() - t0
    starts = random_starts(problem, n, seed)
    runs = run_starts(problem, starts)
    ok, vb = same_optimum(runs["values"], runs["cost"])
    labels = problem.params.labels()
    miss = np.flatnonzero(~ok)
    return {
        "case": name, "free": free, "values": len(labels), "starts": n, "seed": seed,
        "size": [problem.scene.width, problem.scene.height],
        "same_optimum": float(ok.mean()),
        "same_cost": float(np.mean(runs["cost"] <= runs["cost"].min() * (1 + COST_RTOL) + 1e-15)),
        "converged": float(np.mean(
            [s == "successful" for s in runs["status"]])),
        "best_cost": float(runs["cost"].min()),
        "best_minus_truth_max": float(np.abs(vb - true).max()),
        "spread_at_optimum": float(np.abs(runs["values"][ok] - vb).max()) if ok.any() else None,
        "steps_median": float(np.median(runs["steps"])),
        "setup_s": setup_s, "compile_s": runs["compile_s"], "compiles": int(runs["compiles"]),
        "solve_s_median": float(np.median(runs["seconds"])),
        "total_s": float(time.perf_counter() - t0),
        "labels": labels, "truth": true.tolist(), "best": vb.tolist(),
        "misses": len(miss), "first_misses": [  # for a look at what went wrong
            {"start": starts[i].tolist(), "cost": float(runs["cost"][i]),
             "values": runs["values"][i].tolist(), "status": runs["status"][i]}
            for i in miss[:5]],
        "_costs": runs["cost"], "_starts": starts, "_values": runs["values"], "_ok": ok,
    }


def figure(results: list[dict], path: Path) -> None:
    """Per case and run: relative cost above the best against the largest value deviation
    from the best run (scaled as in `same_optimum`); the box is the criterion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(2.9 * len(results), 2.9), squeeze=False)
    for ax, r in zip(axes[0], results):
        vb = np.array(r["best"])
        rel = np.maximum((r["_costs"] - r["best_cost"]) / r["best_cost"], 1e-16)
        dev = np.max(np.abs(r["_values"] - vb) / np.maximum(1.0, np.abs(vb)), axis=1)
        ax.loglog(rel, np.maximum(dev, 1e-12), "o", ms=3, alpha=0.5,
                  color="tab:blue")
        ax.add_patch(plt.Rectangle((1e-16, 1e-12), COST_RTOL, VALUE_TOL, fill=False, ls="--",
                                   lw=0.8))
        ax.set_xlim(3e-17, 1e2)
        ax.set_ylim(3e-13, 1e1)
        ax.set_title(f"{r['case']} ({r['values']} values):\n{r['same_optimum']:.0%} of "
                     f"{r['starts']} at the optimum", fontsize=8)
        ax.set_xlabel("(cost − best) / best", fontsize=7)
        ax.tick_params(labelsize=6)
    axes[0][0].set_ylabel("max |v − v_best| / max(1, |v_best|)", fontsize=7)
    fig.suptitle("python experiments/robustness.py --starts 100", fontsize=7, y=0.01,
                 va="bottom")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--starts", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "robustness.json")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "robustness.png")
    args = p.parse_args(argv)
    results = []
    for name in args.cases:
        r = study(name, args.starts, args.seed)
        results.append(r)
        print(f"{name:10s} {r['values']:3d} values  same optimum {r['same_optimum']:6.1%}  "
              f"same cost {r['same_cost']:6.1%}  "
              f"converged {r['converged']:6.1%}  best−truth {r['best_minus_truth_max']:.4f}  "
              f"spread {r['spread_at_optimum'] or float('nan'):.1e}  "
              f"median {r['solve_s_median']:.2f} s/solve  "
              f"total {r['total_s']:.0f} s", flush=True)
    figure(results, args.figure)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps([{k: v for k, v in r.items() if not k.startswith("_")}
                                    for r in results], indent=1) + "\n")
    print(f"wrote {args.out} and {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
