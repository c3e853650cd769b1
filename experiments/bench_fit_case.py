"""The fitting benchmark's cases (experiments/bench_fit.py): one scene at one size, its Mesa
target, what counts in the error, the problems set up on it and the shared start; one fit
timed as a row, per-step and kernel timings, interleaved rounds."""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "experiments")]

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import tomli_w  # noqa: E402
from bench_render import gl_strings  # noqa: E402

import model  # noqa: F401, E402  (float64 support)
from calib import DEFAULT_FREE, initial_values, make_state, select, setup, solve  # noqa: E402
from calib.results import fitted_images, image_errors  # noqa: E402
from calib.solve import programs  # noqa: E402
from calib.solve.rows import config, jacobian_rows  # noqa: E402
from examples.scenes import at_defaults, doc  # noqa: E402
from model import loads_scene  # noqa: E402
from model.lighting import lighting_key  # noqa: E402
from model.opengl import GLRenderer  # noqa: E402
from model.render import image, prepare  # noqa: E402
from model.state import Lighting  # noqa: E402

ALL = list(DEFAULT_FREE)
SCENES = {"thesis": doc("frame"), "spot": doc("spot")}
GL_FACTS: dict = {}   # the renderer's strings, read while its context is current
DTYPES = {"float64": jnp.float64, "float32": jnp.float32}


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
    GL_FACTS.update(GL_FACTS or gl_strings())  # while its context is current
    case = Case(name, size, truth, at_defaults(truth), target8, gl, visible_highlights(truth))
    t = time.perf_counter()
    case.start = initial_values(case.problem())
    case.init_s = time.perf_counter() - t
    return case


def fit_row(case: Case, solver: str, dtype: str, reduce: bool, generic=False, repeat=1) -> dict:
    p = case.problem(dtype, reduce, generic)
    r = solve(p, solver, start=case.start)
    runs = [r.run_s] + [solve(p, solver, start=case.start).run_s
                        for _ in range(repeat - 1 if r.run_s < 2.0 else 0)]
    covered = np.asarray(p.views[0].geometry.frags.coverage())
    img = image_errors(fitted_images(p, r.state)[0], p.targets[0].display(), p.counted[0], covered)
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
    """ms per call of the compiled residual (`rows`) or Jacobian (`jacobian_rows`)."""
    x, data = jnp.asarray(values, problem.dtype), jax.device_put(problem.data)
    run = programs.compiled(fn or jacobian_rows, config(problem), x, data)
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


