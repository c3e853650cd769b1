"""Benchmark: the compile and run time of a fit against its number of views.

    python experiments/bench_views.py [--folder masonry] [--views 1 2 4]

examples/references/<folder> fitted with its first k views (the others held out), each k in a
fresh process (so none reuses another's compiled programs): the solve's compile and run
seconds and its steps. Views are stacked and one view's computation mapped over them
(calib.problem.batch), so the compile time should not grow with k.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import dataclasses, json, sys
sys.path.insert(0, {root!r})
from calib import DEFAULT_FREE, initial_values, setup, solve
from model import load_scene
scene = load_scene({scene!r})
views = tuple(dataclasses.replace(v, holdout=i >= {k}) for i, v in enumerate(scene.views))
problem = setup(dataclasses.replace(scene, views=views), list(DEFAULT_FREE))
r = solve(problem, start=initial_values(problem))
print(json.dumps({{"views": {k}, "compile_s": r.compile_s, "run_s": r.run_s, "steps": r.steps}}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", default="masonry")
    ap.add_argument("--views", type=int, nargs="+", default=[1, 2, 4])
    a = ap.parse_args(argv)
    scene = ROOT / "examples" / "references" / a.folder / "scene.toml"
    print("| fitting views | compile s | run s | steps |\n|---:|---:|---:|---:|")
    for k in a.views:
        p = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT), scene=str(scene),
                                                               k=k)],
                           capture_output=True, text=True, check=True)
        r = json.loads(p.stdout.strip().splitlines()[-1])
        print(f"| {r['views']} | {r['compile_s']:.1f} | {r['run_s']:.2f} | {r['steps']} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
