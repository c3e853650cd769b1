"""The `many` section of experiments/bench_batch.py: noise trials of one scene fitted by a
sequential loop of `calib.fit` and by `calib.fit_many`, side by side in one fresh process
(see bench_batch's docstring). Run it through bench_batch:

    python experiments/bench_batch.py --section many [--trials 1 4 16 64] [--lockstep 1 all]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from bench_batch import ROOT, Clock, _overlap, _union


def _spans(clock: Clock, fn):
    """(fn(), {"wall", "compile", "run"} seconds), compile from JAX's spans meanwhile."""
    t0 = time.time()
    out = fn()
    t1 = time.time()
    comp = _overlap(_union(clock.spans), t0, t1)
    return out, {"wall": t1 - t0, "compile": comp, "run": t1 - t0 - comp}


def many_child(scene_path: Path, trials: list, lockstep: list, sigma: float,
               sequential_max: int) -> dict:
    """Run in a fresh process: the sequential loop and the batch per N (see the module): the
    loop runs warm (the first fit compiled its programs); each batch runs twice, cold (its
    program for N members compiled) and warm (the same call again)."""
    import numpy as np
    from jax._src import monitoring

    import calib
    from calib.problem.targets import load_target
    from model import load_scene

    clock = Clock()
    monitoring.register_event_time_span_listener(clock.listen)
    scene = load_scene(scene_path)
    clean = [load_target(scene, i).values for i, v in enumerate(scene.views) if not v.holdout]
    rng = np.random.default_rng(0)
    pool = [[np.clip(c + sigma * rng.standard_normal(c.shape), 0, None) for c in clean]
            for _ in range(max(trials))]
    _, first = _spans(clock, lambda: calib.fit(scene, targets=pool[0]))
    out = {"first_fit": first, "rows": []}
    for n in trials:
        row, singles = {"n": n}, None
        if n <= sequential_max:
            singles, row["sequential"] = _spans(
                clock, lambda: [calib.fit(scene, targets=t) for t in pool[:n]])
        for width in lockstep:
            k = n if width == "all" else int(width)
            batch = lambda: calib.fit_many(scene, targets=pool[:n], lockstep=k)
            _, cold = _spans(clock, batch)
            fits, warm = _spans(clock, batch)
            row[f"batch {width}"] = {"cold": cold, "warm": warm}
            if singles is not None:
                row[f"batch {width}"]["max_relative_difference"] = max(
                    float(np.max(np.abs(a.values - b.values) / np.abs(a.values)))
                    for a, b in zip(singles, fits))
                row[f"batch {width}"]["same_status"] = sum(
                    a.solution.status == b.solution.status for a, b in zip(singles, fits))
        row["statuses"] = sorted({f.solution.status for f in fits})
        out["rows"].append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    return out


def many_table(result: dict, lockstep: list) -> str:
    """Markdown: per N, the loop's run seconds and fits per second; per batch, its compile
    (cold minus warm wall) and run (warm) seconds, fits per second (warm), and its gain over
    the loop warm and cold (the batch's compile included)."""
    done = [r for r in result["rows"] if "sequential" in r]
    per_fit = done[-1]["sequential"]["wall"] / done[-1]["n"] if done else float("nan")
    lines = ["| N | loop (s) | loop fits/s | " + " | ".join(
        f"batch ({w}) compile, run (s) | fits/s | gain warm, cold" for w in lockstep) + " |",
        "|---:|" + "---:|" * (2 + 3 * len(lockstep))]
    for r in result["rows"]:
        n, seq = r["n"], r.get("sequential")
        loop = seq["wall"] if seq else per_fit * n
        cells = [str(n), f"{loop:.1f}" + (" (extrapolated)" if seq is None else ""),
                 f"{n / loop:.2f}"]
        for w in lockstep:
            cold, warm = r[f"batch {w}"]["cold"]["wall"], r[f"batch {w}"]["warm"]["wall"]
            cells += [f"{cold - warm:.1f}, {warm:.1f}", f"{n / warm:.2f}",
                      f"{loop / warm:.2f}x, {loop / cold:.2f}x"]
        lines.append("| " + " | ".join(cells) + " |")
    first = result["first_fit"]
    lines.append(f"\n(the process's first fit: {first['wall']:.1f} s, of which "
                 f"{first['compile']:.1f} s compiling)")
    return "\n".join(lines)


def section(a) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("CALIB_CACHE", "JAX_COMPILATION_CACHE_DIR")}
    env["PYTHONPATH"] = str(ROOT)
    cmd = [sys.executable, str(Path(__file__).resolve()), str(a.scene), json.dumps(
        [a.trials, a.lockstep, a.sigma, a.sequential_max])]
    print(f"many: {a.scene}, trials {a.trials}, lockstep {a.lockstep} ...", flush=True)
    proc = subprocess.run(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True, check=False)
    if proc.returncode:
        raise RuntimeError(f"many: the child failed ({proc.returncode})")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    table = many_table(result, a.lockstep)
    print(table)
    return {"scene": str(a.scene), "trials": a.trials, "lockstep": a.lockstep, "sigma": a.sigma,
            "result": result, "table": table}


if __name__ == "__main__":      # the child: bench_many.py SCENE '[trials, lockstep, sigma, max]'
    trials, lockstep, sigma, sequential_max = json.loads(sys.argv[2])
    print(json.dumps(many_child(Path(sys.argv[1]).resolve(), trials, lockstep, sigma,
                                sequential_max)))
