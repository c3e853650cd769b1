"""The fitting benchmark's tables and plot, from its phase files (experiments/bench_fit.py).

    python experiments/bench_fit_report.py [--folder docs/bench_fit] [--plot docs/bench_fit.png]

prints the Markdown tables of docs/benchmarks.md and draws the plot, from the JSON each phase
wrote: grid.json, sizes.json, per_iteration.json, specialization.json, fd.json, cli.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("thesis", "spot")
PHASES = ("grid", "sizes", "per_iteration", "specialization", "fd", "cli")


def load(folder: Path) -> dict:
    """The phases' results, as one dict: rows (grid and sizes), per_iteration,
    specialization, fd, cli (each phase's own `result`; missing phases are left out)."""
    out = {"rows": [], "fd": []}
    for phase in PHASES:
        path = folder / f"{phase}.json"
        if not path.exists():
            continue
        result = json.loads(path.read_text())["result"]
        if phase in ("grid", "sizes"):
            out["rows"] += result
        elif phase == "specialization":   # its fits (faint in the plot), and its timings
            out["rows"] += result["rows"]
            out[phase] = result["entries"]
        else:
            out[phase] = result
    return out


def tables(result: dict) -> str:
    """The docs' Markdown tables from a result: every solver, dtype and residual at the
    smallest size; the sizes; per-step time; `calib fit` against the finite differences."""
    def fit_line(r, size=False):
        star = " *" if "max_steps" in r["status"] else ""
        return ("| " + " | ".join([r["scene"]] + ([f"{r['size']}²"] if size else []) + [
            r["solver"], r["dtype"], r["residual"], str(r["rows"]), f"{r['compile_s']:.1f}",
            f"{r['run_s']:.2f}", f"{r['steps']}{star}", f"{r['max_error']:.3f}",
            f"{r['max_error_shininess_relative']:.3f}", f"{r['rmse_255']:.2f}",
            f"{r['delta_e_mean']:.3f}"]) + " |")

    cols = ("solver | dtype | residual | rows | compile s | run s | steps | largest error | "
            "(shininess relative) | RMSE /255 | ΔE00 |")
    seen, rows = set(), []
    for r in result["rows"]:  # each (scene, size, solver, dtype, residual) once, specialized
        k = (r["scene"], r["size"], r["solver"], r["dtype"], r["residual"])
        if r["key"] == "specialized" and k not in seen:
            seen.add(k)
            rows.append(r)
    small = min(r["size"] for r in rows)
    grid = [r for r in rows if r["size"] == small]
    sized = [r for r in rows if r["size"] > small]
    out = ["| scene | " + cols, "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    out += [fit_line(r) for r in grid] + [""]
    out += ["| scene | size | " + cols, "|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    out += [fit_line(r, True) for r in sized] + [""]
    out += ["| scene | size | ms/step (median) | ms/step (min) | Jacobian ms | plain ms/step | "
            "plain Jacobian ms | triangles | vertices | fragments |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, e in result.get("per_iteration", {}).items():
        plain = e.get("plain", {})
        for z in e["sizes"]:
            z_ = str(z)
            get = lambda d: d.get(z_, d.get(z))
            opt = lambda d: f"{get(d):.2f}" if d else "—"
            out.append(f"| {name} | {z}² | {get(e['ms_per_step']):.2f} | "
                       f"{get(e.get('ms_per_step_min', e['ms_per_step'])):.2f} | "
                       f"{get(e['jacobian_ms']):.2f} | {opt(plain.get('ms_per_step'))} | "
                       f"{opt(plain.get('jacobian_ms'))} | {get(e['triangles'])} | "
                       f"{get(e['vertices'])} | {get(e['fragments'])} |")
    out += ["", "| run | wall s | renders | largest error | (shininess relative) | status |",
            "|---|---:|---:|---:|---:|---|"]
    for run in result.get("cli", {"runs": []})["runs"]:
        out.append(f"| `calib fit`, {run['run']} | {run['wall_s']:.1f} | — | "
                   f"{run['max_error']:.3f} | {run['max_error_shininess_relative']:.3f} | "
                   f"{run['status']}, {run['steps']} steps (solve compile {run['compile_s']:.1f} s, "
                   f"run {run['solve_run_s']:.2f} s) |")
    for f in (f for f in result["fd"] if f["scene"] == "thesis"):
        step = "scipy's default step" if f["diff_step"] is None else f"`diff_step={f['diff_step']}`"
        out.append(f"| FD, {step} | {f['wall_s']:.1f} | {f['renders']} | {f['max_error']:.3f} | "
                   f"{f['max_error_shininess_relative']:.3f} | {f['status']} |")
    return "\n".join(out)


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    marker = {"lm": "o", "gn": "s", "dogleg": "D", "bfgs": "^"}
    sizes = sorted({r["size"] for r in result["rows"]})
    color = dict(zip(sizes, plt.cm.viridis(np.linspace(0, 0.9, len(sizes)))))
    fig, axes = plt.subplots(1, 2, figsize=(15, 5.4))
    for ax, name in zip(axes, SCENES):
        for r in (r for r in result["rows"] if r["scene"] == name):
            full = r["residual"] == "full"
            ax.scatter(max(r["run_s"], 1e-3), max(r["max_error"], 1e-6), marker=marker[r["solver"]],
                       s=28 if r["dtype"] == "float32" else 55, linewidths=1.3,
                       facecolors="none" if full else color[r["size"]], edgecolors=color[r["size"]],
                       alpha=0.55 if r["key"] == "generic" else 1.0)
        for fd in (f for f in result["fd"] if f["scene"] == name):
            t = np.array(fd["trace"]) if fd["trace"] else np.zeros((0, 3))
            label = f"FD on Mesa {fd['size']}², diff_step {fd['diff_step']}"
            ax.plot(t[:, 0], t[:, 2], "-", color="crimson" if fd["diff_step"] else "grey", lw=1)
            ax.scatter(fd["wall_s"], fd["max_error"], marker="*", s=220,
                       color="crimson" if fd["diff_step"] else "grey", label=label, zorder=5)
        if name == "thesis" and result.get("cli"):
            for run, face in zip(result["cli"]["runs"], ("none", "black", "dodgerblue")):
                ax.scatter(run["wall_s"], run["max_error"], marker="P", s=160, edgecolors="black",
                           label=f"calib fit {result['cli']['size']}² end to end, {run['run']}",
                           zorder=5, facecolors=face)
        ax.set(xscale="log", yscale="log", xlabel="run seconds (solve; FD and calib fit: wall)",
               ylabel="largest parameter error (identifiable)", title=f"{name}")
        ax.grid(True, which="both", alpha=0.25)
    handles = [plt.Line2D([], [], ls="", marker=m, color="k", label=s) for s, m in marker.items()]
    handles += [plt.Line2D([], [], ls="", marker="o", color=color[z], label=f"{z}²") for z in sizes]
    handles += [plt.Line2D([], [], ls="", marker="o", mfc="none", color="k",
                           label="hollow: full residual"),
                plt.Line2D([], [], ls="", marker="o", ms=4, color="k", label="small: float32"),
                plt.Line2D([], [], ls="", marker="o", alpha=0.5, color="k", label="faint: generic key")]
    for ax in axes:
        handles += ax.get_legend_handles_labels()[0]
    fig.legend(handles=handles, fontsize=7, loc="center right")
    fig.tight_layout(rect=(0, 0, 0.76, 1))
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", type=Path, default=ROOT / "docs" / "bench_fit")
    ap.add_argument("--plot", type=Path, default=ROOT / "docs" / "bench_fit.png")
    a = ap.parse_args(argv)
    result = load(a.folder)
    print(tables(result))
    plot(result, a.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
