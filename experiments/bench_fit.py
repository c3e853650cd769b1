"""Benchmark: fitting run time against parameter error, and against finite differences on Mesa.

Scenes (from tests/test_fit.py, viewport set to size x size): `thesis` = FRAME, the thesis' rig
(view scale 2.5) and light model with its five materials (masonry, concrete, aluminum, wood,
steel) on the built-in `frame`; `spot` = SPOT, two spheres under an attenuated spot and an
attenuated point light, local viewer. Targets are real OpenGL (Mesa through OSMesa, 8-bit).
Every fit starts from OpenGL's default materials with every material's ambient, diffuse,
specular and shininess free (50 values for thesis, 20 for spot), then runs as `calib fit` does:
`initial_values` (the shininess scan, once per scene and size, shared by every row) and
`solve`.

Largest parameter error, over the identifiable parameters: every material's ambient and diffuse
RGB, and the specular RGB and shininess of materials whose highlight is visible (the truth's
specular term changes >= 50 pixels by > 2/255, tests/test_fit.py); a material without a visible
highlight has a specular color and shininess the images cannot fix. Colors count |fit - true|
on their [0, 1] range, shininess |fit - true| / 128 on its [0, 128] range, so every value is a
fraction of its GL range; `max_error_shininess_relative` counts shininess as |fit - true| / true
instead. Image RMSE (1/255) and mean ΔE00 are calib.diagnose's image errors (8-bit fit vs target).

Phases: (1) the grid, every solver x dtype x residual at the smallest size; (2) the size sweep,
LM and BFGS reduced at every size, LM full up to --full-max; (3) per-iteration time, reduced LM
at the smallest vs the largest size, and its compiled Jacobian alone, interleaved, medians of
--repeat; (4) specialization: the thesis fit, its residual and its Jacobian with `lighting_key`
vs `generic_key` (setup(generic=True)), interleaved, medians; (5) the
finite-difference baseline: scipy.optimize.least_squares (method 'trf', '2-point') over
GLRenderer frames (context and geometry loaded; one residual = one Mesa frame, 8-bit readback,
minus the target), same targets, free values, bounds and start (GL defaults), with scipy's
default diff_step and with --diff-step, each run to its own end in the same run (--fd-budget
only stops a runaway; then the best point evaluated so far is its result); (6) `calib fit` end to end in a subprocess at --cli-size
(cold, then warm persistent compilation cache in a temporary CALIB_CACHE).

    python experiments/bench_fit.py [--quick] [--out docs/bench_fit.json] [--plot docs/bench_fit.png]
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

import jax
import jax.numpy as jnp
import numpy as np
import tomli_w
from bench_render import gl_strings, machine_facts
from scipy.optimize import least_squares

import model  # noqa: F401  (float64 support)
from calib.diagnose import _image_errors
from calib.aot import compiled
from calib.fit import _jacobian, setup, solve
from calib.fit import rows as residual_rows
from calib.init import initial_values
from calib.params import field_of, make_state, select
from model import loads_scene
from model.lighting import lighting_key
from model.opengl import GLRenderer
from model.render import image, prepare
from model.state import Lighting, Material
from tests.test_fit import ALL, FRAME, SPOT, defaults

SCENES = {"thesis": FRAME, "spot": SPOT}
_GL_FACTS: dict = {}
DTYPES = {"float64": jnp.float64, "float32": jnp.float32}


# ------------------------------------------------------------------------------ a case
def doc_at(name: str, size: int) -> dict:
    return {**SCENES[name], "viewport": {"width": size, "height": size}}


def visible_highlights(truth) -> dict:
    """Per material: does its specular term change >= 50 pixels by > 2/255 (the truth)?"""
    geometry, lighting = prepare(truth), truth.lighting_for(0)
    base = np.asarray(image(geometry, lighting, lighting_key(lighting)))
    out = {}
    for name, m in lighting.materials.items():
        dark = dict(lighting.materials, **{name: dataclasses.replace(
            m, specular=jnp.zeros(4, jnp.float32).at[3].set(1.0))})
        lit = Lighting(lighting.lights, dark, lighting.light_model)
        diff = np.abs(base - np.asarray(image(geometry, lit, lighting_key(lit)))).max(-1)
        out[name] = int((diff > 2 / 255).sum()) >= 50
    return out


@dataclasses.dataclass
class Case:
    """One scene at one size: truth, Mesa target, what counts in the error, shared start."""

    name: str
    size: int
    truth: object
    start_scene: object
    target8: np.ndarray
    gl: GLRenderer
    visible: dict
    problems: dict = dataclasses.field(default_factory=dict)
    start: np.ndarray | None = None
    init_s: float = 0.0

    def problem(self, dtype="float64", reduce=True, generic=False, grouped=True):
        k = (dtype, reduce, generic) + (() if grouped else ("plain",))
        if k not in self.problems:
            t = time.perf_counter()
            p = setup(self.start_scene, ALL, targets=[self.target8 / 255.0],
                      dtype=DTYPES[dtype], reduce=reduce, generic=generic, grouped=grouped)
            self.problems[k] = (p, time.perf_counter() - t)
        return self.problems[k][0]

    def errors(self, values) -> dict:
        """Largest error over the identifiable values: colors |fit - true|, shininess
        |fit - true| / 128 (a fraction of GL's range, as colors are of [0, 1]); also with the
        shininess relative, |fit - true| / true, and over every value."""
        params = select(make_state(self.truth), ALL)
        colors, shin, shin_rel, every = [], [], [], []
        for label, v, t in zip(params.labels(), values, params.start_values()):
            material, is_shin = label.split(".")[1], label.endswith("shininess")
            every.append(abs(v - t) / (128.0 if is_shin else 1.0))
            if (".specular" in label or is_shin) and not self.visible[material]:
                continue
            if is_shin:
                shin.append(abs(v - t) / 128.0)
                shin_rel.append(abs(v - t) / t)
            else:
                colors.append(abs(v - t))
        return {"max_error": float(max(colors + shin)), "max_color_error": float(max(colors)),
                "max_shininess_error": float(max(shin, default=0.0)),
                "max_error_shininess_relative": float(max(colors + shin_rel)),
                "max_error_all_values": float(max(every))}


def make_case(name: str, size: int) -> Case:
    truth = loads_scene(tomli_w.dumps(doc_at(name, size)), ROOT)
    gl = GLRenderer(size, size)
    target8 = gl.render(truth)
    _GL_FACTS.update(_GL_FACTS or gl_strings())  # while its context is current
    case = Case(name, size, truth, defaults(truth), target8, gl, visible_highlights(truth))
    t = time.perf_counter()
    case.start = initial_values(case.problem())
    case.init_s = time.perf_counter() - t
    return case


def fit_row(case: Case, solver: str, dtype: str, reduce: bool, generic=False, repeat=1) -> dict:
    p = case.problem(dtype, reduce, generic)
    r = solve(p, solver, start=case.start)
    runs = [r.run_s] + [solve(p, solver, start=case.start).run_s
                        for _ in range(repeat - 1 if r.run_s < 2.0 else 0)]
    img = _image_errors(p, r, 0)
    row = {"scene": case.name, "size": case.size, "solver": solver, "dtype": dtype,
           "residual": "reduced" if reduce else "full", "key": "generic" if generic else "specialized",
           "rows": int(p.residual(r.values).shape[0]), "setup_s": case.problems[(dtype, reduce, generic)][1],
           "init_s": case.init_s, "compile_s": r.compile_s, "run_s": statistics.median(runs),
           "run_s_all": runs, "steps": r.steps, "status": r.status,
           "per_step_ms": 1e3 * statistics.median(runs) / max(r.steps, 1),
           "rmse_255": img["rmse_255"], "delta_e_mean": img["delta_e_mean"], "cost": r.cost,
           "cost_at_truth": p.cost(select(make_state(case.truth), ALL).start_values()),
           **case.errors(r.values)}
    print(f"  {case.name:6s} {case.size:5d}² {solver:6s} {dtype} {row['residual']:7s} {row['key']:11s} "
          f"compile {r.compile_s:5.1f} s run {row['run_s']:6.2f} s {r.steps:4d} steps "
          f"err {row['max_error']:.4f} rmse {img['rmse_255']:.2f} ΔE {img['delta_e_mean']:.3f} {r.status}",
          flush=True)
    return row


def step_ms(case: Case, problem=None) -> float:
    """ms per step of the reduced float64 LM fit (run seconds / steps; compiled already)."""
    r = solve(problem or case.problem(), "lm", start=case.start)
    return 1e3 * r.run_s / max(r.steps, 1)


def kernel_ms(problem, values, fn=None, n=10) -> float:
    """ms per call of the compiled residual (`calib.fit.rows`) or Jacobian (`_jacobian`)."""
    x, data = jnp.asarray(values, problem.dtype), jax.device_put(problem.data)
    run = compiled(fn or _jacobian, problem.config, x, data)
    jax.block_until_ready(run(x, data))
    t = time.perf_counter()
    for _ in range(n):
        jax.block_until_ready(run(x, data))
    return 1e3 * (time.perf_counter() - t) / n


def interleaved(fns: dict, repeat: int) -> dict:
    """{key: [repeat results]} of the timing functions, run in a rotating order."""
    keys, out = list(fns), {k: [] for k in fns}
    for i in range(repeat):
        for k in keys[i % len(keys):] + keys[:i % len(keys)]:
            out[k].append(fns[k]())
    return out


def per_iteration_of(case, name: str, small: int, large: int, repeat: int) -> dict:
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
    config = pair[small].problem().config
    e = {"sizes": [small, large], "ms_per_step": per(med, True),
         "ms_per_step_all": per(t, True), "ratio": med[large, True] / med[small, True],
         "ms_per_step_min": per(least, True),
         "ratio_of_minima": least[large, True] / least[small, True],
         "jacobian_ms": {z: statistics.median(jac[z, True]) for z in (small, large)},
         "values": len(config.touch),
         "groups": len(config.touch) if config.colors is None else max(config.colors) + 1,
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
    groups, start = [], 0
    for g in params.groups:
        groups.append((g.paths[0].split(".")[1], field_of(g.paths[0]), slice(start, start + g.size)))
        start += g.size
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
        from calib.io import write_png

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


# ----------------------------------------------------------------------------- the tables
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
    for name, e in result["per_iteration"].items():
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
    for run in result["cli"]["runs"]:
        out.append(f"| `calib fit`, {run['run']} | {run['wall_s']:.1f} | — | "
                   f"{run['max_error']:.3f} | {run['max_error_shininess_relative']:.3f} | "
                   f"{run['status']}, {run['steps']} steps (solve compile {run['compile_s']:.1f} s, "
                   f"run {run['solve_run_s']:.2f} s) |")
    for f in (f for f in result["fd"] if f["scene"] == "thesis"):
        step = "scipy's default step" if f["diff_step"] is None else f"`diff_step={f['diff_step']}`"
        out.append(f"| FD, {step} | {f['wall_s']:.1f} | {f['renders']} | {f['max_error']:.3f} | "
                   f"{f['max_error_shininess_relative']:.3f} | {f['status']} |")
    return "\n".join(out)


# ----------------------------------------------------------------------------- the plot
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
        for fd in (f for f in result["fd"] + [result.get("fd_long") or {"scene": None}]
                   if f["scene"] == name):
            t = np.array(fd["trace"]) if fd["trace"] else np.zeros((0, 3))
            label = (f"FD on Mesa {fd['size']}², diff_step {fd['diff_step']}"
                     + (", to its end" if fd is result.get("fd_long") else ""))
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


# ------------------------------------------------------------------------------- phases
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 1024])
    ap.add_argument("--full-max", type=int, default=256, help="largest size with full rows")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing (median)")
    ap.add_argument("--fd-size", type=int, default=512)
    ap.add_argument("--fd-budget", type=float, default=1800.0,
                    help="seconds after which an FD run is stopped (thesis; spot gets a quarter)")
    ap.add_argument("--diff-step", type=float, default=0.02, help="the tuned FD run's diff_step")
    ap.add_argument("--cli-size", type=int, default=512)
    ap.add_argument("--quick", action="store_true", help="smoke run: tiny sizes and budgets")
    ap.add_argument("--tables", action="store_true", help="print the docs' tables from --out")
    ap.add_argument("--fd-only", action="store_true",
                    help="only the thesis FD run with --diff-step at --fd-size for --fd-budget "
                         "seconds (inf: to its end), added to --out as 'fd_long'")
    ap.add_argument("--per-iteration-only", action="store_true",
                    help="only section (3) at the smallest and largest --sizes; it replaces "
                         "'per_iteration' in --out (the run's command and load go with it)")
    ap.add_argument("--out", type=Path, default=None, help="JSON (default docs/bench_fit.json)")
    ap.add_argument("--plot", type=Path, default=None, help="PNG (default docs/bench_fit.png)")
    a = ap.parse_args(argv)
    solvers = ("lm", "gn", "dogleg", "bfgs")
    if a.quick:
        a.sizes, a.full_max, a.repeat, a.fd_size, a.fd_budget, a.cli_size = [48, 96], 48, 1, 64, 8, 64
        solvers = ("lm", "bfgs")
        tmp = Path(tempfile.mkdtemp(prefix="bench_fit_"))
        a.out, a.plot = a.out or tmp / "bench_fit.json", a.plot or tmp / "bench_fit.png"
    a.out, a.plot = a.out or ROOT / "docs/bench_fit.json", a.plot or ROOT / "docs/bench_fit.png"
    t_start, load0 = time.perf_counter(), os.getloadavg()
    if a.tables:
        print(tables(json.loads(a.out.read_text())))
        return 0
    if a.fd_only:
        result = json.loads(a.out.read_text())
        c = make_case("thesis", a.fd_size)
        result["machine"]["gl"] = result["machine"].get("gl") or _GL_FACTS
        if "error" in result["machine"]["gl"]:
            result["machine"]["gl"] = dict(_GL_FACTS)
        result["fd_long"] = {**fd_baseline(c, a.diff_step, a.fd_budget), "loadavg_start": load0,
                             "loadavg_end": os.getloadavg(),
                             "command": "python experiments/bench_fit.py " + " ".join(argv or sys.argv[1:])}
        a.out.write_text(json.dumps(result, indent=1) + "\n")
        plot(result, a.plot)
        return 0
    cases: dict = {}

    def case(name, size):
        if (name, size) not in cases:
            cases[name, size] = make_case(name, size)
            c = cases[name, size]
            print(f"{name} {size}²: init scan {c.init_s:.1f} s, visible highlights "
                  f"{[m for m, v in c.visible.items() if v]}", flush=True)
        return cases[name, size]

    rows = []
    small, large = min(a.sizes), max(a.sizes)
    if a.per_iteration_only:
        result = json.loads(a.out.read_text())
        result["per_iteration"] = {name: per_iteration_of(case, name, small, large, a.repeat)
                                   for name in SCENES}
        result["per_iteration_run"] = {
            "command": "python experiments/bench_fit.py " + " ".join(argv or sys.argv[1:]),
            "loadavg_start": load0, "loadavg_end": os.getloadavg()}
        a.out.write_text(json.dumps(result, indent=1) + "\n")
        return 0
    print("(1) grid: every solver, dtype and residual", flush=True)
    for name in SCENES:
        for solver in solvers:
            for dtype in DTYPES:
                for reduce in (True, False):
                    rows.append(fit_row(case(name, small), solver, dtype, reduce, repeat=2))
    print("(2) sizes", flush=True)
    for size in sorted(a.sizes)[1:]:
        for name in SCENES:
            for solver, dtype, reduce in (("lm", "float64", True), ("lm", "float32", True),
                                          ("bfgs", "float64", True), ("lm", "float64", False)):
                if reduce or size <= a.full_max:
                    rows.append(fit_row(case(name, size), solver, dtype, reduce))
    print("(3) per-iteration time, reduced LM, smallest vs largest size", flush=True)
    per_iteration = {name: per_iteration_of(case, name, small, large, a.repeat) for name in SCENES}
    print("(4) specialization on the thesis rig", flush=True)
    special = []
    for size, reduce in ((a.cli_size, True), (small, False)):
        c = case("thesis", size)
        for generic in (False, True):
            rows.append(fit_row(c, "lm", "float64", reduce, generic=generic))
        ps = {g: c.problem("float64", reduce, g) for g in (False, True)}
        step = interleaved({g: (lambda p=p, c=c: step_ms(c, p)) for g, p in ps.items()},
                           a.repeat if reduce else 1)
        res = interleaved({g: (lambda p=p, c=c: kernel_ms(p, c.start, residual_rows)) for g, p in ps.items()},
                          a.repeat)
        jac = interleaved({g: (lambda p=p, c=c: kernel_ms(p, c.start)) for g, p in ps.items()}, a.repeat)
        entry = {"size": size, "residual": "reduced" if reduce else "full",
                 "keys": {("generic" if g else "specialized"): repr(p.views[0].key) for g, p in ps.items()}}
        for label, d in (("ms_per_step", step), ("residual_ms", res), ("jacobian_ms", jac)):
            m = {g: statistics.median(v) for g, v in d.items()}
            entry[label] = {"specialized": m[False], "generic": m[True], "saving": 1 - m[False] / m[True]}
        special.append(entry)
        print(f"  {size}² {entry['residual']}: saving per step {entry['ms_per_step']['saving']:.0%}, "
              f"residual {entry['residual_ms']['saving']:.0%}, Jacobian "
              f"{entry['jacobian_ms']['saving']:.0%}", flush=True)
    print("(5) finite differences over Mesa", flush=True)
    fd = []
    for name, size, budget in (("thesis", a.fd_size, a.fd_budget), ("spot", small, a.fd_budget / 4)):
        for diff_step in (None, a.diff_step):
            fd.append(fd_baseline(case(name, size), diff_step, budget))
    print("(6) calib fit, end to end", flush=True)
    cli = cli_runs(a.cli_size)
    compare = comparison(cli, fd)
    result = {"command": "python experiments/bench_fit.py " + " ".join(argv or sys.argv[1:]),
              "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(a).items()},
              "machine": {**machine_facts(), "gl": _GL_FACTS, "loadavg_start": load0,
                          "loadavg_end": os.getloadavg()},
              "total_s": time.perf_counter() - t_start,
              "cases": {f"{n} {z}": {"visible_highlights": c.visible, "init_s": c.init_s,
                                      "fragments": len(c.problem().views[0].sel)}
                        for (n, z), c in cases.items()},
              "rows": rows, "per_iteration": per_iteration, "specialization": special, "fd": fd,
              "cli": cli, "compare": compare}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    plot(result, a.plot)
    print(f"wrote {a.out} and {a.plot} in {result['total_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
