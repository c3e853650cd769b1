"""Benchmark: rasterize once, re-shade when lighting changes, side by side with Mesa.

For a thesis structure under the thesis rig and materials (examples/thesis/scene.toml with the
viewport replaced) at size x size pixels, measure

* prepare     one-time rasterization, `model.render.prepare(scene)` (numpy), wall time;
* re-shade    a jitted `model.render.image` of the Lighting pytree (geometry fixed, on the device
              once, passed as data; the static state key `lighting_key`), compile time
              (`jax.jit(f).lower(...).compile()`) and run time (a different lighting every run:
              every material's diffuse scaled), and its parts: `vertex_colors` alone,
              `interpolate` alone, `composite` alone, `shade` (fragment colors, no compositing);
* generic     the same re-shade with `generic_key` (every enabled light runs the spot,
              attenuation and highlight code), to show what specialization saves;
* Mesa        `GLRenderer.render(scene, 0, lighting)` with the context and geometry kept loaded
              and a changed lighting each run (the whole frame: state, draw, glFinish, readback),
              and its first call (context, geometry, llvmpipe's shader compile) separately.

The box this runs on is shared and noisy: measurements of one size are interleaved round-robin
(re-shade, Mesa, generic, ... in a rotating order), every variant is warmed up first, and the
figures are medians; `ratio` is the median of the per-round ratios Mesa / re-shade, measured
side by side. Run time is the wall time of one call, dispatch and `block_until_ready` included.

    python experiments/bench_render.py [--sizes 256 512 1024] [--repeat N]
        [--scene building|frame|dome] [--out docs/bench_render.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import model  # noqa: F401  (enables float64 support; arrays stay float32)
from model.lighting import generic_key, lighting_key
from model.raster import composite, interpolate
from model.render import image, prepare, shade, to_uint8, vertex_colors
from model.scene import loads_scene

EXAMPLE = ROOT / "examples" / "thesis" / "scene.toml"
# Cameras for the other structures (the example's camera frames the building).
CAMERAS = {"frame": ([23.0, 13.5, 30.0], [0.0, 3.5, 0.0]),
           "dome": ([22.0, 14.0, 30.0], [0.0, 4.0, 0.0])}
EXTRA_MATERIALS = {"frame": ("wood", "steel"), "dome": ("steel",)}


# ------------------------------------------------------------------------------ the scene
def scene_text(shape: str, size: int) -> str:
    """The thesis example with a size x size viewport; for frame/dome also its camera, mesh and
    the thesis presets it needs."""
    text = EXAMPLE.read_text()
    text, n = re.subn(r"\[viewport\][^\[]*", f"[viewport]\nwidth = {size}\nheight = {size}\n\n",
                      text, count=1)
    assert n == 1, "examples/thesis/scene.toml has no [viewport] table"
    if shape != "building":
        eye, center = CAMERAS[shape]
        text = re.sub(r"(?m)^eye = .*$", f"eye = {eye}", text)
        text = re.sub(r"(?m)^center = .*$", f"center = {center}", text)
        extra = "".join(f'[materials.{m}]\npreset = "{m}"\n\n' for m in EXTRA_MATERIALS[shape])
        text = text.replace("[[objects]]", extra + "[[objects]]")
        text = text.replace('mesh = "building"', f'mesh = "{shape}"')
    return text


def varied(lighting, n: int):
    """`n` lightings, each with every material's diffuse RGB scaled by its own factor (same
    static key as `lighting`), on the device before any timing starts."""
    out = []
    for i in range(n):
        s = 1.0 - 0.4 * i / max(n - 1, 1)
        mats = {k: eqx.tree_at(lambda m: m.diffuse, m, m.diffuse.at[:3].multiply(s))
                for k, m in lighting.materials.items()}
        out.append(jax.block_until_ready(eqx.tree_at(lambda l: l.materials, lighting, mats)))
    return out


# -------------------------------------------------------------------------------- machine
def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _mem_total_gib() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return None


def _version(name: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def machine_facts() -> dict:
    return {
        "nproc": os.cpu_count(),
        "nproc_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "cpu_model": _cpu_model(),
        "mem_total_gib": _mem_total_gib(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": _version("jaxlib"),
        "numpy": np.__version__,
        "equinox": _version("equinox"),
        "PyOpenGL": _version("PyOpenGL"),
        "jax_devices": [str(d) for d in jax.devices()],
        "env": {k: os.environ[k] for k in ("XLA_FLAGS", "LP_NUM_THREADS", "GALLIUM_DRIVER",
                                           "PYOPENGL_PLATFORM") if k in os.environ},
    }


def gl_strings() -> dict:
    """GL_RENDERER, GL_VERSION, GL_VENDOR of the current OSMesa context (after a render)."""
    try:
        from model.opengl import gl
        GL = gl()[0]
        return {k: GL.glGetString(getattr(GL, f"GL_{k.upper()}")).decode()
                for k in ("renderer", "version", "vendor")}
    except Exception as exc:  # noqa: BLE001 - facts only
        return {"error": str(exc)}


# ------------------------------------------------------------------------------- timing
def _wall(fn, *args) -> float:
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0


def _compile(fn, *args):
    """(compiled, lower s, compile s) of jax.jit(fn) for these arguments."""
    t0 = time.perf_counter()
    lowered = jax.jit(fn).lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return compiled, t1 - t0, time.perf_counter() - t1


def _ms(xs) -> float:
    return statistics.median(xs) * 1e3


def bench_size(shape: str, size: int, repeat: int, prepare_repeat: int, log) -> dict:
    from model.opengl import GLRenderer

    scene = loads_scene(scene_text(shape, size), EXAMPLE.parent, f"{shape}@{size}")
    base = scene.lighting_for(0)
    key, gkey = lighting_key(base), generic_key(base)
    lightings = varied(base, repeat)

    prep = []
    for _ in range(prepare_repeat):
        t0 = time.perf_counter()
        geometry = prepare(scene)
        prep.append(time.perf_counter() - t0)
    log(f"  prepare {', '.join(f'{p:.2f}' for p in prep)} s")
    t0 = time.perf_counter()
    geo = jax.block_until_ready(jax.device_put(geometry))  # on the device once, then data
    put_s = time.perf_counter() - t0
    P, U = len(geometry.frags.pixel), len(geometry.eye_positions)

    # Compile: every function of (geometry, lighting) or of fixed colors.
    front, back = vertex_colors(geo, base, key)
    colors = shade(geo, base, key)
    fns = {
        "image": (lambda g, l: image(g, l, key), (geo, base)),
        "image_generic": (lambda g, l: image(g, l, gkey), (geo, base)),
        "shade": (lambda g, l: shade(g, l, key), (geo, base)),
        "vertex_colors": (lambda g, l: vertex_colors(g, l, key), (geo, base)),
        "interpolate": (lambda f, b, g: interpolate(f, b, g.frags, flat_vertex=g.flat_vertex),
                        (front, back, geo)),
        "composite": (lambda c, g: composite(c, g.frags, g.background), (colors, geo)),
    }
    compiled, lower_s, compile_s = {}, {}, {}
    for name, (fn, args) in fns.items():
        compiled[name], lower_s[name], compile_s[name] = _compile(fn, *args)
    log("  compile " + ", ".join(f"{k} {lower_s[k] + compile_s[k]:.2f}" for k in fns) + " s")
    renderer = GLRenderer(size, size)
    t0 = time.perf_counter()
    gl_image = renderer.render(scene, 0, base)
    mesa_first = time.perf_counter() - t0
    gl = gl_strings()

    # Each variant is one call with round i's lighting (or fixed inputs for the parts).
    calls = {
        "image": lambda i: compiled["image"](geo, lightings[i]),
        "mesa": lambda i: renderer.render(scene, 0, lightings[i]),
        "image_generic": lambda i: compiled["image_generic"](geo, lightings[i]),
        "shade": lambda i: compiled["shade"](geo, lightings[i]),
        "vertex_colors": lambda i: compiled["vertex_colors"](geo, lightings[i]),
        "interpolate": lambda i: compiled["interpolate"](front, back, geo),
        "composite": lambda i: compiled["composite"](colors, geo),
    }
    for name, call in calls.items():  # warm up
        for i in range(min(2, repeat)):
            jax.block_until_ready(call(i))
    times = {name: [] for name in calls}
    names = list(calls)
    for i in range(repeat):
        shift = i % len(names)
        for name in names[shift:] + names[:shift]:
            times[name].append(_wall(calls[name], i))
    ratios = [m / r for m, r in zip(times["mesa"], times["image"])]

    # The two renderers draw the same picture: compare one frame.
    last = repeat - 1
    ours = to_uint8(compiled["image"](geo, lightings[last]))
    theirs = renderer.render(scene, 0, lightings[last])
    agree = float(np.mean(np.all(np.abs(ours.astype(int) - theirs.astype(int)) <= 1, axis=-1)))
    renderer.close()
    del gl_image

    run_ms = {name: _ms(ts) for name, ts in times.items()}
    out = {
        "size": size, "width": size, "height": size, "triangles": len(scene.mesh.triangles),
        "mesh_vertices": len(scene.mesh.positions), "visible_fragments": P,
        "visible_vertices": U, "two_sided": bool(back is not None),
        "key": repr(key), "generic_key": repr(gkey),
        "prepare_s": statistics.median(prep), "prepare_s_all": prep, "device_put_s": put_s,
        "lower_s": lower_s, "compile_s": compile_s,
        "compile_total_s": {k: lower_s[k] + compile_s[k] for k in fns},
        "run_ms_median": run_ms,
        "run_ms_min": {name: min(ts) * 1e3 for name, ts in times.items()},
        "run_ms_all": {name: [t * 1e3 for t in ts] for name, ts in times.items()},
        "mesa_first_call_s": mesa_first,
        "ratio_mesa_over_reshade_median_of_rounds": statistics.median(ratios),
        "ratio_mesa_over_reshade_of_medians": run_ms["mesa"] / run_ms["image"],
        "ratio_generic_over_specialized": run_ms["image_generic"] / run_ms["image"],
        "pixels_within_1_of_mesa": agree,
        "max_rss_gib_so_far": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        "gl": gl,
    }
    log(f"  re-shade {run_ms['image']:.2f} ms, generic {run_ms['image_generic']:.2f} ms, "
        f"Mesa {run_ms['mesa']:.2f} ms, ratio {out['ratio_mesa_over_reshade_median_of_rounds']:.2f}")
    return out


# ------------------------------------------------------------------------------- report
def tables(results: list[dict]) -> str:
    """Two Markdown tables: the headline and where the time goes."""
    def table(header, row):
        return [header, "|" + "---:|" * header.count(" | ") + "---:|"] + [
            f"| {r['size']}² | " + row(r, r["run_ms_median"]) + " |" for r in results]

    rows = table("| size | triangles | visible fragments | prepare s | compile s | re-shade ms "
                 "| generic-key re-shade ms | Mesa frame ms | Mesa / re-shade |",
                 lambda r, ms: f"{r['triangles']} | {r['visible_fragments']} "
                               f"| {r['prepare_s']:.2f} | {r['compile_total_s']['image']:.2f} "
                               f"| {ms['image']:.1f} | {ms['image_generic']:.1f} "
                               f"| {ms['mesa']:.1f} "
                               f"| {r['ratio_mesa_over_reshade_median_of_rounds']:.2f}")
    rows += [""] + table(
        "| size | visible vertices | vertex_colors ms | interpolate ms | composite ms | shade ms "
        "| generic compile s | Mesa first call s | pixels within 1/255 of Mesa |",
        lambda r, ms: f"{r['visible_vertices']} | {ms['vertex_colors']:.2f} "
                      f"| {ms['interpolate']:.1f} | {ms['composite']:.1f} | {ms['shade']:.1f} "
                      f"| {r['compile_total_s']['image_generic']:.2f} "
                      f"| {r['mesa_first_call_s']:.2f} | {100 * r['pixels_within_1_of_mesa']:.3f}%")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    ap.add_argument("--repeat", type=int, default=40, help="timed rounds per size (default 40)")
    ap.add_argument("--prepare-repeat", type=int, default=2,
                    help="timed prepare() calls per size, median reported (default 2)")
    ap.add_argument("--scene", choices=("building", "frame", "dome"), default="building")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench_render.json")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.prepare_repeat < 1 or min(args.sizes) < 1:
        ap.error("--repeat, --prepare-repeat and --sizes must be positive")
    if hasattr(jax.config, "jax_enable_compilation_cache"):  # cold compiles: no disk cache
        jax.config.update("jax_enable_compilation_cache", False)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    facts = machine_facts()
    started = time.time()
    load_before = os.getloadavg()
    jax.block_until_ready(jax.jit(lambda x: x * 2)(jnp.ones(3)))  # XLA's one-time start-up
    results = []
    for size in args.sizes:
        log(f"{args.scene} {size}x{size}")
        results.append(bench_size(args.scene, size, args.repeat, args.prepare_repeat, log))
    table = tables(results)
    facts["gl"] = results[0]["gl"] if results else {}
    report = {
        "command": "python experiments/bench_render.py " + " ".join(sys.argv[1:] if argv is None
                                                                   else argv),
        "scene": args.scene, "repeat": args.repeat, "prepare_repeat": args.prepare_repeat,
        "machine": facts, "load_average_before": load_before, "load_average_after": os.getloadavg(),
        "started_unix": started, "wall_s": time.time() - started,
        "dtype": "float32", "results": results, "table_markdown": table,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(args.out.suffix + ".tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    tmp.replace(args.out)
    gl = facts["gl"]
    print(f"{args.scene}, thesis rig and materials; {facts['nproc']} x {facts['cpu_model']}, "
          f"jax {facts['jax']}, {gl.get('renderer', '?')} ({gl.get('version', '?')}); "
          f"load average {load_before[0]:.1f} -> {report['load_average_after'][0]:.1f}\n")
    print(table)
    print(f"\nwritten {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
