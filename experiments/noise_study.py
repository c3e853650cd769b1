"""Noise study: parameter error against target noise, next to the Cramér–Rao bound.

For an unbiased estimator from a target with independent per-channel errors of variance σ²,
Cov(v̂) >= σ² (JᵀJ)⁻¹, J the residual's Jacobian at the truth (the per-triangle reduction has
the full residual's JᵀJ, so the reduced J serves). Each trial draws a truth near the case's
nominal values (colors ± 0.03, shininess × e^±0.1, so that 8-bit rounding errors differ from
trial to trial), renders it in float64 with the model, corrupts it, and fits from the nominal
values; every trial and noise level is one member of one batch (calib.batch.solve_many: one
compiled program over the targets, `Problem.with_targets`). Noise kinds:

- clean        the float64 render itself (error: the solver's tolerance);
- 8-bit        round(255·c)/255 only: deterministic, bound with σ² = (1/255)²/12;
- gauss        + N(0, σ²) per channel, σ = 1, 2, 5, 10 (/255), kept in float: the bound's model;
- gauss+8-bit  the same noise, then clipped and rounded to 8 bits (what a saved image holds),
               bound with σ² + (1/255)²/12.

Reported per noise level and parameter: RMS error over trials, the bound's RMS standard
deviation √mean(σ² [(JᵀJ)⁻¹]_ii), their ratio, and the standard error `calib.diagnose` reports
(cluster-robust over triangles) against the RMS error.

Cases: `highlight` (a painted sphere, ambient, diffuse, specular and shininess free) and
`building` (the thesis building under the thesis rig, masonry / concrete / aluminum ambient
and diffuse free: large, slowly shaded planar faces).

    python experiments/noise_study.py [--trials 50 20] [--cases highlight building]
        [--out docs/noise_study.json] [--figure docs/figures/noise_study.png]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import jax.numpy as jnp
import numpy as np
from robustness import HIGHLIGHT, make_problem

import model  # noqa: F401
from calib import diagnose
from calib.batch.solve import solve_many
from calib.results import fitted_images
from calib.solve import jacobian

Q2 = (1 / 255) ** 2 / 12          # variance of uniform rounding to 8 bits
SIGMAS = (1, 2, 5, 10)            # Gaussian σ in 1/255
BUILDING = {
    "viewport": {"width": 160, "height": 120},
    "camera": {"projection": "perspective", "fovy": 30.0, "near": 1.0, "far": 9999999.0,
               "eye": [55.0, 28.0, 75.0], "center": [0.0, 8.0, 0.0], "up": [0.0, 1.0, 0.0]},
    "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis", "view_scale": 1.0},
    "render": {"background": [0.1, 0.1, 0.15]},
    "materials": {m: {"preset": m} for m in ("masonry", "concrete", "aluminum")},
    "objects": [{"mesh": "building"}]}
CASES = {
    "highlight": (HIGHLIGHT, ["materials.*.ambient", "materials.*.diffuse",
                              "materials.*.specular", "materials.*.shininess"]),
    "building": (BUILDING, ["materials.*.ambient", "materials.*.diffuse"]),
}


def levels() -> list[tuple[str, float, float]]:
    """(name, Gaussian σ, the bound's σ²) per noise level."""
    out = [("clean", 0.0, 0.0), ("8-bit", 0.0, Q2)]
    out += [(f"gauss {s}/255", s / 255, (s / 255) ** 2) for s in SIGMAS]
    out += [(f"gauss {s}/255 + 8-bit", s / 255, (s / 255) ** 2 + Q2) for s in SIGMAS]
    return out


def perturbed(nominal: np.ndarray, labels: list, bounds, rng) -> np.ndarray:
    v = nominal.copy()
    for i, label in enumerate(labels):
        if label.endswith("shininess"):
            v[i] = nominal[i] * np.exp(rng.uniform(-0.1, 0.1))
        else:
            v[i] = nominal[i] + rng.uniform(-0.03, 0.03)
        v[i] = np.clip(v[i], bounds[i][0] + 1e-3, bounds[i][1] - 1e-3)
    return v


def study(name: str, trials: int, seed: int = 0) -> dict:
    doc, free = CASES[name]
    t0 = time.perf_counter()
    problem, nominal = make_problem(doc, free)
    params = problem.params
    labels, bounds = params.labels(), params.bounds()

    def render_truth(values):   # float64, the fitted view
        return fitted_images(problem, params.state(jnp.asarray(values)))[0]
    rng = np.random.default_rng(seed)
    lv = levels()
    err = np.zeros((len(lv), trials, len(labels)))
    crb_var = np.zeros((len(lv), trials, len(labels)))
    se = np.zeros_like(err)
    fails = np.zeros(len(lv), int)
    members = []                      # (trial, level, truth, its Problem): one batch
    for t in range(trials):
        truth = perturbed(nominal, labels, bounds, rng)
        clean = render_truth(truth)
        J = jacobian(problem, truth)
        inv_diag = np.diag(np.linalg.inv(J.T @ J))
        noise = rng.standard_normal(clean.shape)
        for k, (_, sigma, var) in enumerate(lv):
            y = clean + sigma * noise
            if "8-bit" in lv[k][0]:
                y = np.rint(np.clip(y, 0, 1) * 255) / 255
            members.append((t, k, truth, problem.with_targets([y])))
            crb_var[k, t] = var * inv_diag
    print(f"  {name}: {len(members)} fits in one batch ({time.perf_counter() - t0:.0f} s)",
          flush=True)
    fits = solve_many([m[3] for m in members], [nominal] * len(members))
    for (t, k, truth, _), r in zip(members, fits):
        fails[k] += r.status != "successful"
        err[k, t] = r.values - truth
        se[k, t] = diagnose(r, profile=False).stderr  # the local (Cramér–Rao-like) s.e.
    rmse = np.sqrt(np.mean(err ** 2, axis=1))
    crb = np.sqrt(np.mean(crb_var, axis=1))
    rows = []
    for k, (lname, sigma, var) in enumerate(lv):
        ratio = rmse[k] / crb[k] if var > 0 else np.full(len(labels), np.nan)
        rows.append({"level": lname, "sigma_255": sigma * 255, "bound_sigma_255": np.sqrt(var) * 255,
                     "rmse": rmse[k].tolist(), "crb": crb[k].tolist(), "ratio": ratio.tolist(),
                     "bias": np.mean(err[k], axis=0).tolist(),
                     "reported_se": np.sqrt(np.mean(se[k] ** 2, axis=0)).tolist(),
                     "failed_fits": int(fails[k])})
    return {"case": name, "free": free, "labels": labels, "trials": trials,
            "nominal": nominal.tolist(), "levels": rows,
            "seconds": time.perf_counter() - t0}


def _summary(row: dict) -> tuple[float, float, float, float]:
    """Median and max ratio RMSE/bound, median reported se / RMSE, median RMSE."""
    ratio = np.array(row["ratio"], float)
    rse = np.array(row["reported_se"]) / np.maximum(np.array(row["rmse"]), 1e-300)
    return (float(np.nanmedian(ratio)) if np.isfinite(ratio).any() else np.nan,
            float(np.nanmax(ratio)) if np.isfinite(ratio).any() else np.nan,
            float(np.median(rse)), float(np.median(row["rmse"])))


def table(results: list[dict]) -> str:
    lines = [("| case | noise | bound σ (1/255) | median RMSE | median RMSE / bound "
              "| max RMSE / bound | median reported se / RMSE | failed fits |"),
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        for row in r["levels"]:
            med, mx, rse, rm = _summary(row)
            f = lambda x, p=2: "—" if not np.isfinite(x) else f"{x:.{p}f}"
            lines.append(f"| {r['case']} | {row['level']} | {row['bound_sigma_255']:.3f} | "
                         f"{rm:.2e} | {f(med)} | {f(mx)} | {f(rse)} | "
                         f"{row['failed_fits']}/{r['trials']} |")
    return "\n".join(lines)


def figure(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(4.4 * len(results), 6.2), squeeze=False)
    for c, r in enumerate(results):
        labels = r["labels"]
        groups = {}
        for i, label in enumerate(labels):
            g = label.split(".")[-1].split("[")[0]
            groups.setdefault(g, []).append(i)
        colors = dict(zip(groups, ("tab:blue", "tab:orange", "tab:green", "tab:red")))
        top, bottom = axes[0][c], axes[1][c]
        for kind, marker, ls in (("gauss", "o", "-"), ("+ 8-bit", "s", "--")):
            rows = [row for row in r["levels"] if row["level"].startswith("gauss")
                    and (("8-bit" in row["level"]) == (kind == "+ 8-bit"))]
            x = np.array([row["bound_sigma_255"] for row in rows])
            for g, idx in groups.items():
                if g == "shininess":
                    continue
                rm = np.array([[row["rmse"][i] for i in idx] for row in rows]).mean(axis=1)
                top.loglog(x, rm, marker=marker, ls=ls, color=colors[g], ms=4,
                           label=f"{g} ({kind})" if c == 0 else None)
            ratio = np.array([row["ratio"] for row in rows])
            bottom.semilogx(x, np.median(ratio, axis=1), marker=marker, ls=ls, color="k", ms=4,
                            label=f"median over values ({kind})")
            bottom.fill_between(x, ratio.min(axis=1), ratio.max(axis=1), color="k", alpha=0.08)
        q = next(row for row in r["levels"] if row["level"] == "8-bit")
        xq = q["bound_sigma_255"]
        for g, idx in groups.items():
            if g == "shininess":
                continue
            top.loglog([xq], [np.mean([q["rmse"][i] for i in idx])], marker="*", ms=10,
                       color=colors[g], ls="none")
            crb_rows = [row for row in r["levels"] if row["level"].startswith("gauss")
                        and "8-bit" not in row["level"]]
            xs = np.array([xq] + [row["bound_sigma_255"] for row in crb_rows])
            cb = [np.mean([q["crb"][i] for i in idx])] + [np.mean([row["crb"][i] for i in idx])
                                                          for row in crb_rows]
            top.loglog(xs, cb, color=colors[g], lw=0.8, ls=":")
        qr = np.array(q["ratio"])
        bottom.semilogx([xq], [np.median(qr)], marker="*", ms=10, color="tab:purple", ls="none",
                        label="8-bit only (median)")
        bottom.vlines(xq, qr.min(), qr.max(), color="tab:purple", lw=1)
        bottom.axhline(1.0, color="gray", lw=0.8)
        top.set_title(f"{r['case']} ({len(labels)} values, {r['trials']} trials)", fontsize=9)
        top.set_ylabel("RMS error (dotted: Cramér–Rao)", fontsize=8)
        bottom.set_ylabel("RMS error / Cramér–Rao", fontsize=8)
        bottom.set_xlabel("σ of the bound (1/255); ★ = 8-bit rounding only", fontsize=8)
        bottom.set_yscale("log")
        for ax in (top, bottom):
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=6)
    axes[1][0].legend(fontsize=6)
    fig.suptitle("python experiments/noise_study.py", fontsize=8, y=0.005, va="bottom")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--trials", nargs="+", type=int, default=[50, 20],
                   help="trials per case (one number for all, or one per case)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "noise_study.json")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "noise_study.png")
    args = p.parse_args(argv)
    trials = args.trials * len(args.cases) if len(args.trials) == 1 else args.trials
    results = [study(name, n, args.seed) for name, n in zip(args.cases, trials)]
    figure(results, args.figure)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1) + "\n")
    print(table(results))
    print(f"wrote {args.out} and {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
