"""Benchmark: fitting run time against parameter error, and against finite differences on Mesa.

    python experiments/bench_fit.py [--phase grid sizes per_iteration specialization fd cli]
                                    [--quick] [--folder docs/bench_fit]
    python experiments/bench_fit_report.py        # the docs' tables and plot from the phases

Scenes (examples/scenes, viewport set to size x size): `thesis` = frame.toml, the thesis' rig
(view scale 2.5) and light model with its five materials (masonry, concrete, aluminum, wood,
steel) on the built-in `frame`; `spot` = spot.toml, two spheres under an attenuated spot and an
attenuated point light, local viewer. Targets are real OpenGL (Mesa through OSMesa, 8-bit).
Every fit starts from OpenGL's default materials with every material's ambient, diffuse,
specular and shininess free (50 values for thesis, 20 for spot), then runs as `calib fit` does:
the shininess scan (once per scene and size, shared by every row) and the solve.

Largest parameter error, over the identifiable parameters: every material's ambient and diffuse
RGB, and the specular RGB and shininess of materials whose highlight is visible (the truth's
specular term changes >= 50 pixels by > 2/255); a material without a visible highlight has a
specular color and shininess the images cannot fix. Colors count |fit - true| on their [0, 1]
range, shininess |fit - true| / 128 on its [0, 128] range, so every value is a fraction of its
GL range; `max_error_shininess_relative` counts shininess as |fit - true| / true instead. Image
RMSE (1/255) and mean ΔE00 are calib.results.errors' (8-bit fit vs target).

Phases, one function each, each writing <folder>/<phase>.json with its command and machine:
grid (every solver x dtype x residual at the smallest size); sizes (LM and BFGS reduced at
every size, LM full up to --full-max); per_iteration (reduced LM at the smallest vs the
largest size, grouped and plain forward mode, and the compiled Jacobian alone, interleaved,
medians of --repeat); specialization (the thesis fit, its residual and its Jacobian with
`lighting_key` vs `generic_key`); fd (scipy.optimize.least_squares, 'trf', '2-point', over
GLRenderer frames: one residual = one Mesa frame, same targets, free values, bounds and start,
with scipy's default diff_step and with --diff-step, each run to its own end; --fd-budget only
stops a runaway); cli (`calib fit` end to end in a subprocess at --cli-size: cold, then with a
warm persistent compilation cache, then with one OpenBLAS thread).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "experiments")]

import numpy as np  # noqa: E402
import tomli_w  # noqa: E402
from bench_fit_case import (DTYPES, GL_FACTS, SCENES, Case, doc_at, fit_row,  # noqa: E402
                            interleaved, kernel_ms, make_case, step_ms, visible_highlights)
from bench_render import machine_facts  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

from calib.results.record import now  # noqa: E402
from calib.solve.rows import config, rows as residual_rows  # noqa: E402
from calib.tables.io import write_png  # noqa: E402
from model import loads_scene  # noqa: E402
from model.opengl import GLRenderer  # noqa: E402
from model.state import Lighting, Material  # noqa: E402

PHASES = ("grid", "sizes", "per_iteration", "specialization", "fd", "cli")
SOLVERS = ("lm", "gn", "dogleg", "bfgs")


# ------------------------------------------------------------------------------- phases
def _per_iteration(case, name: str, small: int, large: int, repeat: int) -> dict:
    """Section (3): ms per reduced LM step at the smallest and largest size, grouped (the
    default) and plain forward mode with optimistix's own LM step, interleaved."""
    pair = {z: case(name, z) for z in (small, large)}
    t = interleaved({(z, g): (lambda c=c, g=g: step_ms(c, c.problem(grouped=g)))
                     for z, c in pair.items() for g in (True, False)}, repeat)
    jac = interleaved({(z, g): (lambda c=c, g=g: kernel_ms(c.problem(grouped=g), c.start))
                       for z, c in pair.items() for g in (True, False)}, repeat)
    med = {k: statistics.median(v) for k, v in t.items()}
    least = {k: min(v) for k, v in t.items()}
    per = lambda d, g: {z: d[z, g] for z in (small, large)}
    cfg = config(pair[small].problem())
    e = {"sizes": [small, large], "ms_per_step": per(med, True),
         "ms_per_step_all": per(t, True), "ratio": med[large, True] / med[small, True],
         "ms_per_step_min": per(least, True),
         "ratio_of_minima": least[large, True] / least[small, True],
         "jacobian_ms": {z: statistics.median(jac[z, True]) for z in (small, large)},
         "values": len(cfg.touch),
         "groups": len(cfg.touch) if cfg.colors is None else max(cfg.colors) + 1,
         "plain": {"ms_per_step": per(med, False), "ms_per_step_all": per(t, False),
                   "ratio": med[large, False] / med[small, False],
                   "jacobian_ms": {z: statistics.median(jac[z, False]) for z in (small, large)}},
         "triangles": {z: int(np.asarray(c.problem().views[0].A).shape[0]) for z, c in pair.items()},
         "vertices": {z: len(c.problem().views[0].geometry.eye_positions) for z, c in pair.items()},
         "fragments": {z: len(c.problem().views[0].sel) for z, c in pair.items()}}
    print(f"  {name}: {med[small, True]:.2f} ms/step at {small}², {med[large, True]:.2f} at "
          f"{large}², ratio {e['ratio']:.2f} (plain: {med[small, False]:.2f}, "
          f"{med[large, False]:.2f}, ratio {e['plain']['ratio']:.2f}); Jacobian "
          f"{e['jacobian_ms'][small]:.2f} vs {e['jacobian_ms'][large]:.2f} ms; "
          f"triangles {e['triangles']}", flush=True)
    return e


# ------------------------------------------------------------------ finite differences on Mesa
class _OutOfTime(Exception):
    pass


def fd_baseline(case: Case, diff_step, budget_s: float) -> dict:
    """least_squares('2-point', 'trf') over Mesa frames, stopped after budget_s (best point)."""
    p = case.problem()
    params, base = p.params, case.start_scene.lighting_for(0)
    lights = tuple(dataclasses.replace(l, **{f.name: np.asarray(getattr(l, f.name))
                                             for f in dataclasses.fields(l) if f.name not in
                                             ("enabled", "frame")}) for l in base.lights)
    groups = [(g.paths[0].owner, g.field.name, s) for g, s in params.slices()]
    target = case.target8.astype(np.float64)
    lo, hi = np.array(params.bounds()).T
    state = {"n": 0, "best": (np.inf, None), "trace": [], "render_s": 0.0}
    t0 = time.perf_counter()

    def lighting_of(x):
        mats = {n: {f: np.array(getattr(m, f), np.float32) for f in
                    ("ambient", "diffuse", "specular", "emission", "shininess")}
                for n, m in base.materials.items()}
        for name, f, s in groups:
            if f == "shininess":
                mats[name][f] = np.float32(x[s][0])
            else:
                mats[name][f][:3] = x[s]
        return Lighting(lights, {n: Material(**m) for n, m in mats.items()}, base.light_model)

    def fun(x):
        if time.perf_counter() - t0 > budget_s:
            raise _OutOfTime
        t = time.perf_counter()
        r = (case.gl.render(case.start_scene, 0, lighting_of(x)).astype(np.float64) - target)
        state["render_s"] += time.perf_counter() - t
        r = r.reshape(-1) / 255.0
        state["n"] += 1
        cost = float(r @ r)
        if cost < state["best"][0]:
            state["best"] = (cost, x.copy())
            state["trace"].append([time.perf_counter() - t0, state["n"], case.errors(x)["max_error"]])
        return r

    x0 = np.clip(params.start_values(), lo, hi)
    status = "stopped at the budget"
    try:
        kw = {} if diff_step is None else {"diff_step": diff_step}
        res = least_squares(fun, x0, bounds=(lo, hi), method="trf", jac="2-point", **kw)
        status = f"converged: {res.message}"
    except _OutOfTime:
        pass
    wall = time.perf_counter() - t0
    x = state["best"][1]
    out = {"scene": case.name, "size": case.size, "diff_step": diff_step, "budget_s": budget_s,
           "wall_s": wall, "renders": state["n"], "render_s": state["render_s"],
           "ms_per_render": 1e3 * state["render_s"] / state["n"],
           "status": status, "trace": state["trace"], **case.errors(x)}
    print(f"  FD {case.name} {case.size}² diff_step {diff_step}: {wall:.1f} s, {state['n']} renders, "
          f"err {out['max_error']:.4f} ({status})", flush=True)
    return out


# ------------------------------------------------------------------------ calib fit, CLI
CLI_RUNS = (("cold", {}), ("warm", {}), ("warm, OPENBLAS_NUM_THREADS=1", {"OPENBLAS_NUM_THREADS": "1"}))


def cli_runs(size: int) -> dict:
    """`calib fit` of the thesis scene at size² in a subprocess: with a cold persistent
    compilation cache, warm, and warm with one OpenBLAS thread."""
    truth_doc = doc_at("thesis", size)
    truth = loads_scene(tomli_w.dumps(truth_doc), ROOT)
    errors = Case("thesis", size, truth, None, None, None, visible_highlights(truth)).errors
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_png(tmp / "target.png", GLRenderer(size, size).render(truth))
        doc = {**truth_doc, "materials": {m: {} for m in truth_doc["materials"]}}
        (tmp / "fit.toml").write_text(tomli_w.dumps(doc))
        env = dict(os.environ, CALIB_CACHE=str(tmp / "cache"))
        cmd = [sys.executable, "-m", "calib.cli", "fit", str(tmp / "fit.toml"), "--target",
               str(tmp / "target.png"), "-o", str(tmp / "fitted.toml"), "--report",
               str(tmp / "report.json"), "--quiet"]
        out = []
        for run, extra in CLI_RUNS:
            t = time.perf_counter()
            proc = subprocess.run(cmd, env={**env, **extra}, capture_output=True, text=True, check=False,
                                  cwd=ROOT)
            wall = time.perf_counter() - t
            rep = json.loads((tmp / "report.json").read_text())
            values = np.concatenate([e["value"] for e in rep["parameters"].values()])
            out.append({"run": run, "wall_s": wall, "rc": proc.returncode,
                        "steps": rep["solver"]["steps"], "status": rep["solver"]["status"],
                        "compile_s": rep["seconds"]["compile"], "solve_run_s": rep["seconds"]["run"],
                        "rmse_255": rep["image_errors"]["rmse_255"],
                        "delta_e_mean": rep["image_errors"]["delta_e_mean"],
                        "outliers": rep.get("outliers"), **errors(values)})
            print(f"  calib fit {size}² {out[-1]['run']}: {wall:.1f} s (solve compile "
                  f"{out[-1]['compile_s']:.1f}, run {out[-1]['solve_run_s']:.2f}), err "
                  f"{out[-1]['max_error']:.4f}, rc {proc.returncode}", flush=True)
    return {"size": size, "command": " ".join(["calib"] + cmd[3:]), "runs": out}


def comparison(cli: dict, fd: list) -> list:
    """Each `calib fit` run against each thesis FD run: time and error ratios, the floor
    (>= 10x smaller error in >= 50x less wall time) with both error measures."""
    out = []
    for run in cli["runs"]:
        for f in (f for f in fd if f["scene"] == "thesis" and f["size"] == cli["size"]):
            row = {"calib_fit": run["run"], "calib_fit_s": run["wall_s"], "fd_diff_step": f["diff_step"],
                   "fd_s": f["wall_s"], "fd_status": f["status"], "time_ratio": f["wall_s"] / run["wall_s"]}
            for m in ("max_error", "max_error_shininess_relative"):
                row[m] = {"calib_fit": run[m], "fd": f[m], "ratio": f[m] / max(run[m], 1e-12)}
                row[m]["floor_met"] = bool(row["time_ratio"] >= 50 and row[m]["ratio"] >= 10)
            out.append(row)
            print(f"  {run['run']:30s} {run['wall_s']:6.1f} s err {run['max_error']:.4f} vs FD "
                  f"(diff_step {f['diff_step']}) {f['wall_s']:6.1f} s err {f['max_error']:.4f}: "
                  f"{row['time_ratio']:.1f}x time, {row['max_error']['ratio']:.1f}x error "
                  f"({row['max_error_shininess_relative']['ratio']:.1f}x, shininess relative)",
                  flush=True)
    return out




def phase_grid(a, case) -> list:
    """Every solver x dtype x residual at the smallest size."""
    return [fit_row(case(name, min(a.sizes)), solver, dtype, reduce, repeat=2)
            for name in SCENES for solver in a.solvers for dtype in DTYPES
            for reduce in (True, False)]


def phase_sizes(a, case) -> list:
    """LM (float64, float32) and BFGS reduced at every larger size, LM full up to --full-max."""
    return [fit_row(case(name, size), solver, dtype, reduce)
            for size in sorted(a.sizes)[1:] for name in SCENES
            for solver, dtype, reduce in (("lm", "float64", True), ("lm", "float32", True),
                                          ("bfgs", "float64", True), ("lm", "float64", False))
            if reduce or size <= a.full_max]


def phase_per_iteration(a, case) -> dict:
    """ms per reduced LM step at the smallest vs the largest size."""
    return {name: _per_iteration(case, name, min(a.sizes), max(a.sizes), a.repeat)
            for name in SCENES}


def phase_specialization(a, case) -> dict:
    """The thesis fit, residual and Jacobian with the specialized vs the generic key."""
    entries, rows = [], []
    for size, reduce in ((a.cli_size, True), (min(a.sizes), False)):
        c = case("thesis", size)
        rows += [fit_row(c, "lm", "float64", reduce, generic=g) for g in (False, True)]
        ps = {g: c.problem("float64", reduce, g) for g in (False, True)}
        timings = {
            "ms_per_step": interleaved({g: (lambda p=p, c=c: step_ms(c, p)) for g, p in ps.items()},
                                       a.repeat if reduce else 1),
            "residual_ms": interleaved({g: (lambda p=p, c=c: kernel_ms(p, c.start, residual_rows))
                                        for g, p in ps.items()}, a.repeat),
            "jacobian_ms": interleaved({g: (lambda p=p, c=c: kernel_ms(p, c.start))
                                        for g, p in ps.items()}, a.repeat)}
        entry = {"size": size, "residual": "reduced" if reduce else "full",
                 "keys": {("generic" if g else "specialized"): repr(p.views[0].key)
                          for g, p in ps.items()}}
        for label, d in timings.items():
            m = {g: statistics.median(v) for g, v in d.items()}
            entry[label] = {"specialized": m[False], "generic": m[True],
                            "saving": 1 - m[False] / m[True]}
        entries.append(entry)
        print(f"  {size}² {entry['residual']}: saving per step {entry['ms_per_step']['saving']:.0%}, "
              f"residual {entry['residual_ms']['saving']:.0%}, Jacobian "
              f"{entry['jacobian_ms']['saving']:.0%}", flush=True)
    return {"entries": entries, "rows": rows}


def phase_fd(a, case) -> list:
    """The finite-difference baseline over Mesa frames, thesis at --fd-size, spot small."""
    return [fd_baseline(case(name, size), diff_step, budget)
            for name, size, budget in (("thesis", a.fd_size, a.fd_budget),
                                       ("spot", min(a.sizes), a.fd_budget / 4))
            for diff_step in (None, a.diff_step)]


def phase_cli(a, case) -> dict:
    """`calib fit` end to end, and its comparison with the thesis FD runs (fd.json)."""
    cli = cli_runs(a.cli_size)
    fd_file = a.folder / "fd.json"
    fd = json.loads(fd_file.read_text())["result"] if fd_file.exists() else []
    return {**cli, "compare": comparison(cli, fd)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phase", nargs="+", choices=PHASES, default=list(PHASES))
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 1024])
    ap.add_argument("--full-max", type=int, default=256, help="largest size with full rows")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing (median)")
    ap.add_argument("--fd-size", type=int, default=512)
    ap.add_argument("--fd-budget", type=float, default=1800.0,
                    help="seconds after which an FD run is stopped (thesis; spot gets a quarter)")
    ap.add_argument("--diff-step", type=float, default=0.02, help="the tuned FD run's diff_step")
    ap.add_argument("--cli-size", type=int, default=512)
    ap.add_argument("--quick", action="store_true", help="smoke run: tiny sizes and budgets")
    ap.add_argument("--folder", type=Path, default=ROOT / "docs" / "bench_fit",
                    help="where each phase writes <phase>.json")
    a = ap.parse_args(argv)
    a.solvers = SOLVERS
    if a.quick:
        a.sizes, a.full_max, a.repeat, a.fd_size, a.fd_budget, a.cli_size = [48, 96], 48, 1, 64, 8, 64
        a.solvers = ("lm", "bfgs")
        a.folder = Path(tempfile.mkdtemp(prefix="bench_fit_"))
    a.folder.mkdir(parents=True, exist_ok=True)
    cases: dict = {}

    def case(name, size):
        if (name, size) not in cases:
            cases[name, size] = c = make_case(name, size)
            print(f"{name} {size}²: init scan {c.init_s:.1f} s, visible highlights "
                  f"{[m for m, v in c.visible.items() if v]}", flush=True)
        return cases[name, size]

    for phase in a.phase:
        print(f"({phase}) {globals()['phase_' + phase].__doc__.splitlines()[0]}", flush=True)
        t0, load0 = time.perf_counter(), os.getloadavg()
        result = globals()["phase_" + phase](a, case)
        record = {"phase": phase, "command": "python experiments/bench_fit.py " + " ".join(
            argv or sys.argv[1:]), "date": now(), "seconds": time.perf_counter() - t0,
            "machine": {**machine_facts(), "gl": GL_FACTS, "loadavg_start": load0,
                        "loadavg_end": os.getloadavg()},
            "cases": {f"{n} {z}": {"visible_highlights": c.visible, "init_s": c.init_s}
                      for (n, z), c in cases.items()}, "result": result}
        (a.folder / f"{phase}.json").write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {', '.join(a.phase)} in {a.folder}; the tables and the plot: "
          f"python experiments/bench_fit_report.py --folder {a.folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
