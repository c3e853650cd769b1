"""Benchmark: where a fit's time goes, stage by stage, cold and warm, for two code trees; and
many fits of one scene, one after another against one batch.

    python experiments/bench_batch.py --section stages [--before /tmp/before] [--repeat 3]
                                      [--scene examples/references/masonry/scene.toml]
    python experiments/bench_batch.py --section many [--trials 1 4 16 64] [--lockstep 1 all]
                                      [--sequential-max 64]
    python experiments/bench_batch.py --section refset [--before /tmp/before]
                                      [--refset-mode display|linear|per_fragment]

stages: `calib.fit.fit` of the scene (the default free set), in a fresh process per code tree
(this checkout, and with --before another checkout of the project, e.g. a
`git worktree add /tmp/before <commit>`), without a persistent compilation cache. The first
fit of the process is *cold* (every program traced and compiled), the next --repeat fits are
*warm* (the programs in memory; figures are their medians). Each stage is the time spent in
the functions `calib.fit` calls for it, wrapped where `calib.fit` names them:

    load + setup             model.load_scene, calib.problem.setup
    start scan               calib.solve.initial_values (the shininess grid)
    solve                    calib.solve.solve (every start of the multi-start)
    fitted images + outliers fitted_images, outliers.find and refit (its solve included), degenerate
    diagnosis                calib.results.diagnose (with the shininess profiles)
    held-out views           the held-out views' images (rasterized, rendered) and errors
    total                    load + the whole calib.fit

and is split into *compile* (tracing, lowering and XLA compilation, the union of the spans
JAX reports for them, on any thread: a program compiled ahead on the background thread counts
in the stage that runs meanwhile) and *run* (the rest). The trees' fitted values and the largest
difference between them are reported too. Figures go to --out (JSON) and stdout as a table.

refset: the reference set's 8 display folders as one `calib fit` sweep, cold (a fresh cache
folder) and warm, per code tree, with the fitted values compared; with --refset-mode linear
or per_fragment, the six material folders drawn so (`framebuffer_srgb = true`, or
`shade_model = "phong"`: experiments/preset_library.py's scene files, written once and
fitted by each tree; every value free, no ties).

many: noise trials of the scene's fitted targets (each view's target plus Gaussian noise of
--sigma, in its stored values: linear radiance for the references, clipped at 0), fitted in a
fresh process without a persistent compilation cache (experiments/bench_many.py). One fit
first compiles the single fit's programs. Then per N of --trials: a sequential loop of
`calib.fit` over N trials (warm), and `calib.fit_many` of the same N trials (per --lockstep:
1, or "all" members in one vmap) twice: cold (its program for N members compiled) and warm;
compile is cold minus warm. Fits per second are N over the warm seconds; the batch's members
are compared with the loop's fits (largest relative value difference, statuses). Beyond
--sequential-max trials the loop is not run: its figures are
extrapolated from the largest N it ran, at its per-fit run time (marked).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "references" / "masonry" / "scene.toml"
STAGES = ("load + setup", "start scan", "solve", "fitted images + outliers", "diagnosis",
          "held-out views", "total")
# the names calib.fit calls each stage by (those a code tree lacks are skipped)
HOOKS = {"setup": "load + setup", "initial_values": "start scan", "solve": "solve",
         "fitted_images": "fitted images + outliers", "find": "fitted images + outliers",
         "refit": "fitted images + outliers", "degenerate": "fitted images + outliers",
         "diagnose": "diagnosis", "view_image": "held-out views", "holdout_shots": "held-out views",
         "compile_ahead": "load + setup", "images_ahead": "load + setup",
         "load_target": "held-out views", "image_errors": "held-out views"}
COMPILE_EVENTS = ("/jax/core/compile/jaxpr_trace_duration",
                  "/jax/core/compile/jaxpr_to_mlir_module_duration",
                  "/jax/core/compile/backend_compile_duration")


class Clock:
    """Per stage, wall seconds and the compile spans inside them (JAX's time-span events)."""

    def __init__(self):
        self.wall, self.spans, self.stage = {}, [], None

    def listen(self, event, start, end, **_):
        if event in COMPILE_EVENTS:
            self.spans.append((start, end))

    def timed(self, fn, stage):
        def wrapper(*args, **kwargs):
            if self.stage is not None:  # nested in a stage already timed
                return fn(*args, **kwargs)
            self.stage, t0 = stage, time.time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.wall.setdefault(stage, []).append((t0, time.time()))
                self.stage = None
        return wrapper

    def stages(self, start, end) -> dict:
        """{stage: {"wall", "compile", "run"}} seconds for the calls in [start, end]."""
        merged = _union(self.spans)
        out = {}
        for stage, calls in self.wall.items():
            calls = [(a, b) for a, b in calls if a >= start and b <= end]
            wall = sum(b - a for a, b in calls)
            comp = sum(_overlap(merged, a, b) for a, b in calls)
            out[stage] = {"wall": wall, "compile": comp, "run": wall - comp}
        comp = _overlap(merged, start, end)
        out["total"] = {"wall": end - start, "compile": comp, "run": end - start - comp}
        return out


def _union(spans):
    out = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _overlap(merged, a, b) -> float:
    return sum(max(0.0, min(b, y) - max(a, x)) for x, y in merged)


def child(scene_path: Path, repeat: int) -> dict:
    """Run in the tree under test: one cold and `repeat` warm fits, timed stage by stage."""
    from jax._src import monitoring

    clock = Clock()
    monitoring.register_event_time_span_listener(clock.listen)
    import calib.fit  # noqa: F401  (the package's `fit` shadows its module's name)
    from model import load_scene

    fit_module = sys.modules["calib.fit"]

    for name, stage in HOOKS.items():
        if hasattr(fit_module, name):
            setattr(fit_module, name, clock.timed(getattr(fit_module, name), stage))
    runs = []
    for _ in range(1 + repeat):
        t0 = time.time()
        clock.stage, t_load = "load + setup", time.time()
        scene = load_scene(scene_path)
        clock.wall.setdefault("load + setup", []).append((t_load, time.time()))
        clock.stage = None
        result = fit_module.fit(scene)
        t1 = time.time()
        runs.append({"stages": clock.stages(t0, t1), "status": result.solution.status,
                     "steps": int(result.solution.steps),
                     "values": [float(v) for v in result.values],
                     "stderr": [float(v) for v in result.diagnosis.stderr],
                     "identified": [bool(v) for v in result.diagnosis.identified],
                     "flat": list(result.diagnosis.flat),
                     "labels": list(result.diagnosis.labels)})
    return {"cold": runs[0], "warm": runs[1:]}


def run_tree(tree: Path, scene: Path, repeat: int) -> dict:
    """The child in a fresh process with `tree` first on the path, no compilation cache."""
    env = {k: v for k, v in os.environ.items() if k not in ("CALIB_CACHE", "JAX_COMPILATION_CACHE_DIR")}
    env["PYTHONPATH"] = str(tree)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--scene", str(scene),
           "--repeat", str(repeat)]
    proc = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=False)
    if proc.returncode:
        raise RuntimeError(f"{tree}: {proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _median(runs: list, stage: str, part: str) -> float:
    return statistics.median(r["stages"].get(stage, {}).get(part, 0.0) for r in runs)


def table(results: dict) -> str:
    """Markdown: per stage, per tree, cold (compile + run) and warm."""
    trees = list(results)
    head = "| stage | " + " | ".join(f"{t} cold (s) | {t} cold compile | {t} warm (s)"
                                     for t in trees) + " |"
    lines = [head, "|---|" + "---:|" * (3 * len(trees))]
    for stage in STAGES:
        cells = []
        for t in trees:
            cold, warm = results[t]["cold"]["stages"].get(stage), results[t]["warm"]
            cells += [f"{cold['wall']:.2f}" if cold else "—",
                      f"{cold['compile']:.2f}" if cold else "—",
                      f"{_median(warm, stage, 'wall'):.3f}"]
        name = f"**{stage}**" if stage == "total" else stage
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare_values(results: dict) -> list:
    """Per value, where the trees' warm fits differ: the difference in the before tree's
    standard errors."""
    if len(results) < 2:
        return []
    (na, a), (nb, b) = list(results.items())[:2]
    ra, rb = a["warm"][0], b["warm"][0]
    out = []
    for label, va, vb, se in zip(ra["labels"], ra["values"], rb["values"], rb["stderr"]):
        out.append({"label": label, na: va, nb: vb, "difference": va - vb,
                    "in_stderr": (va - vb) / se if se == se and se > 0 else None})
    return out


def section_stages(a) -> dict:
    trees = {"after": ROOT}
    if a.before:
        trees = {"before": a.before, "after": ROOT}
    results = {}
    for name, tree in trees.items():
        print(f"stages: {name} ({tree}) ...", flush=True)
        results[name] = run_tree(Path(tree), a.scene, a.repeat)
    print(table(results))
    diffs = compare_values(results)
    if diffs:
        worst = max(diffs, key=lambda d: abs(d["in_stderr"] or 0.0))
        print(f"largest value difference: {worst['label']} {worst['difference']:+.3g} "
              f"({worst['in_stderr']} s.e.)")
        for name in results:
            r = results[name]["warm"][0]
            print(f"  {name}: {r['status']}, {r['steps']} steps, flat {r['flat']}, "
                  f"identified {sum(r['identified'])}/{len(r['identified'])}")
    return {"scene": str(a.scene), "repeat": a.repeat, "trees": {k: str(v) for k, v in trees.items()},
            "results": results, "values": diffs, "table": table(results)}


# --------------------------------------------------------------------------- imports
def _import_times(stderr: str) -> tuple[float, list]:
    """(seconds, [(seconds, module)] of the top-level imports, largest first) from the
    `python -X importtime` log in `stderr` (a top-level entry's time includes its imports)."""
    top = []
    for line in stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| ( *)(\S+)", line)
        if m and not m.group(2):
            top.append((int(m.group(1)) / 1e6, m.group(3)))
    top.sort(reverse=True)
    return sum(t for t, _ in top), top


def commands(scene: Path, tmp: Path) -> dict:
    """The command lines whose imports are measured (arguments after `calib`)."""
    return {"--help": ["--help"], "render": ["render", str(scene), "-o", str(tmp / "r.png")],
            "export": ["export", str(scene), "--format", "md", "-o", str(tmp / "t.md"), "--force"],
            "fit": ["fit", str(scene), "-o", str(tmp / "fitted.toml"), "--quiet"]}


def section_imports(a) -> dict:
    """Per command, the seconds its process spends importing (python -X importtime, every
    import of the run, lazy ones included) and the largest top-level modules; and the wall
    time of `calib --help` (median of 5 whole processes). Each tree in a fresh process."""
    trees = {"after": ROOT, **({"before": a.before} if a.before else {})}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=str(tree), CALIB_CACHE=str(tmp / f"cache-{name}"))
            res = {}
            for cmd, args in commands(a.scene, tmp).items():
                proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "calib.cli",
                                       *args], env=env, cwd=tree, capture_output=True,
                                      text=True, check=False)
                total, top = _import_times(proc.stderr)
                res[cmd] = {"rc": proc.returncode, "import_s": total,
                            "largest": [[m, round(t, 3)] for t, m in top[:6]]}
            walls = []
            for _ in range(5):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "calib.cli", "--help"], env=env, cwd=tree,
                               capture_output=True, check=False)
                walls.append(time.perf_counter() - t0)
            res["help_wall_s"] = statistics.median(walls)
            out[name] = res
            print(f"imports ({name}): --help {res['help_wall_s']:.3f} s wall; " + ", ".join(
                f"{c} {res[c]['import_s']:.2f} s" for c in commands(a.scene, tmp)), flush=True)
    table = imports_table(out)
    print(table)
    return {"scene": str(a.scene), "results": out, "table": table}


def imports_table(out: dict) -> str:
    """Markdown: per command and tree, its import seconds and largest top-level modules."""
    lines = ["| command | " + " | ".join(f"{t} import (s)" for t in out) +
             " | largest imports (" + list(out)[0] + ") |", "|---|" + "---:|" * len(out) + "---|"]
    for cmd in ("--help", "render", "export", "fit"):
        big = ", ".join(f"{m} {t:.2f}" for m, t in out[list(out)[0]][cmd]["largest"][:4])
        lines.append(f"| `calib {cmd}` | " + " | ".join(f"{out[t][cmd]['import_s']:.2f}"
                                                        for t in out) + f" | {big} |")
    lines.append("| `calib --help`, whole process (median of 5) | " + " | ".join(
        f"{out[t]['help_wall_s']:.3f}" for t in out) + " | |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- many
REFSET = ("masonry", "concrete", "aluminum_polished", "aluminum_brushed", "wood", "steel",
          "building", "frame")


def refset_scenes(tree: Path, mode: str, folder: Path) -> list[str]:
    """The sweep's scene files: the 8 display folders of `tree`, or the six material folders
    in `mode` ("linear", "per_fragment") written to `folder` (targets by absolute path)."""
    if mode == "display":
        return [str(tree / "examples" / "references" / f / "scene.toml") for f in REFSET]
    sys.path.insert(0, str(ROOT / "experiments"))
    import preset_library as lib

    how = ("linear", None) if mode == "linear" else ("display", {"shade_model": "phong"})
    return [str(lib.scene_file(f, how[0], folder, how[1])) for f in lib.MATERIALS]


def refset_tree(tree: Path, mode: str = "display") -> dict:
    """The `refset_scenes` as one `calib fit` sweep in a fresh process with `tree` first on
    the path: cold (an empty cache folder), then warm (the same cache, another OUTDIR)."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PYTHONPATH": str(tree), "CALIB_CACHE": f"{tmp}/cache"}
        scenes = refset_scenes(tree, mode, Path(tmp) / "scenes")
        for run in ("cold", "warm"):
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "calib.cli", "fit", *scenes, "-o",
                                   f"{tmp}/{run}/", "--quiet"], env=env, cwd=tree,
                                  capture_output=True, text=True, check=False)
            wall = time.perf_counter() - t0
            with open(f"{tmp}/{run}/results.csv", newline="") as f:
                rows = list(csv.DictReader(f))
            out[run] = {"wall_s": wall, "rc": proc.returncode,
                        "values": {f"{r['scene']} {r['parameter']}": float(r["value"])
                                   for r in rows},
                        "stderr": {f"{r['scene']} {r['parameter']}": float(r["stderr"] or "nan")
                                   for r in rows}}
            print(f"  {tree}: {run} {wall:.1f} s, rc {proc.returncode}", flush=True)
    return out


def section_refset(a) -> dict:
    """The reference set as a sweep, this checkout and --before side by side; and where the
    fitted values differ, by how many standard errors."""
    trees = {"after": ROOT} | ({"before": a.before.resolve()} if a.before else {})
    out = {name: refset_tree(tree, a.refset_mode) for name, tree in trees.items()}
    if a.before:
        v0, v1, se = (out["before"]["cold"]["values"], out["after"]["cold"]["values"],
                      out["before"]["cold"]["stderr"])
        z = [abs(v1[k] - v0[k]) / se[k] for k in v0 if se[k] > 0]
        out["largest_difference_in_stderr"] = max(z, default=0.0)
        out["moved"] = sorted({k.split()[0] for k in v0 if v1[k] != v0[k]})
        print(f"  values moved in {out['moved'] or 'no folder'}, at most "
              f"{out['largest_difference_in_stderr']:.3f} standard errors", flush=True)
    return out


def section_many(a) -> dict:
    """The loop of fits against the batch (experiments/bench_many.py)."""
    from bench_many import section

    return section(a)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--section", choices=("stages", "imports", "many", "refset"), nargs="+",
                    default=["stages", "imports"])
    ap.add_argument("--scene", type=Path, default=SCENE)
    ap.add_argument("--before", type=Path, help="another checkout to time side by side")
    ap.add_argument("--repeat", type=int, default=3, help="warm fits (median)")
    ap.add_argument("--refset-mode", choices=("display", "linear", "per_fragment"),
                    default="display", help="refset: the folders and how they are drawn")
    ap.add_argument("--out", type=Path, help="JSON with every figure")
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 4, 16, 64],
                    help="many: batch sizes N")
    ap.add_argument("--lockstep", nargs="+", default=["1"],
                    help="many: members solved at once (an integer, or 'all')")
    ap.add_argument("--sigma", type=float, default=0.005,
                    help="many: the trials' Gaussian noise, in the targets' stored values")
    ap.add_argument("--sequential-max", type=int, default=64,
                    help="many: the largest N the sequential loop runs (beyond: extrapolated)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.scene.resolve(), a.repeat)))
        return 0
    a.scene = a.scene.resolve()
    record = {"command": "python experiments/bench_batch.py " + " ".join(argv or sys.argv[1:]),
              "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}
    for section in a.section:
        t0, load0 = time.perf_counter(), os.getloadavg()
        result = globals()["section_" + section](a)
        record[section] = {"seconds": time.perf_counter() - t0, "loadavg_start": load0,
                           "loadavg_end": os.getloadavg(), **result}
    if a.out:
        a.out.write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
