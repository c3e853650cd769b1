"""What a render and a fit need in memory: peak resident memory per pixel and per triangle.

    python experiments/memory.py [--sizes 256 1024 2048 4096] [--spheres 100 400 800 1000]
        [--out docs/memory.json]

Each measurement runs in a fresh process (so that one does not inherit another's high-water
mark) and reports its peak resident memory (ru_maxrss):

- pixels: the thesis building (5,412 triangles) at size² pixels, `calib render` (rasterize,
  shade, write the PNG) and `calib fit` of its three materials to that render (one view, 5
  steps). Bytes per pixel is the slope of the peak against the pixel count.
- triangles: `calib render` at 256² of a sphere of n segments and n / 2 rings (about n²
  triangles), filling the view. Bytes per triangle is the slope against the triangle count.

model/budget.py's estimate uses the largest slope of each.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import resource, sys, tomllib, tomli_w, pathlib
sys.path.insert(0, {root!r})
import calib.cli
from model import load_scene
what, size, n, folder = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), pathlib.Path(sys.argv[4])
doc = tomllib.loads((pathlib.Path({root!r}) / "examples/thesis/scene.toml").read_text())
doc["viewport"] = {{"width": size, "height": size}}
if n:
    doc["camera"].update(eye=[0.0, 0.0, 3.0], center=[0.0, 0.0, 0.0])
    doc["objects"] = [{{"mesh": "sphere", "material": "masonry",
                       "params": {{"radius": 1.0, "segments": n, "rings": n // 2}}}}]
if what == "fit":
    doc["materials"] = {{m: {{}} for m in doc["materials"]}}
    doc["views"] = [{{"target": "target.png"}}]
(folder / "scene.toml").write_text(tomli_w.dumps(doc))
args = [what, str(folder / "scene.toml"), "-o", str(folder / ("out.png" if what == "render" else "f.toml"))]
if what == "fit":
    args += ["--max-steps", "5", "--quiet", "--no-init", "--keep-outliers"]
code = calib.cli.main(args)
triangles = len(load_scene(folder / "scene.toml").mesh.triangles)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, triangles, code)
"""


def peak(what: str, size: int, n: int = 0) -> tuple[int, int]:
    """(peak resident bytes, triangles) of one `calib render` or `calib fit` at size² (of a
    sphere of n segments, n > 0, else the building) in a new process."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        env = {**os.environ, "CALIB_CACHE": "off", "CALIB_MEMORY_LIMIT": "1T"}
        child = [sys.executable, "-c", CHILD.format(root=str(ROOT))]
        if what == "fit":
            subprocess.run(child + ["render", str(size), str(n), tmp], check=True,
                           capture_output=True, env=env)
            (folder / "out.png").rename(folder / "target.png")
        p = subprocess.run(child + [what, str(size), str(n), tmp], capture_output=True,
                           text=True, env=env)
        rss, triangles, code = p.stdout.split()[-3:]
        if code != "0" and not (what == "fit" and code == "1"):   # 1: stopped at 5 steps
            raise RuntimeError(p.stderr)
        return int(rss), int(triangles)


def sweep(what: str, points: list, per: str) -> list[dict]:
    """Peaks at each point ((size, n) pairs); the slope per pixel or triangle from the first."""
    rows, base = [], None
    for size, n in points:
        rss, triangles = peak(what, size, n)
        count = size * size if per == "pixel" else triangles
        base = base or (rss, count)
        slope = (rss - base[0]) / (count - base[1]) if count != base[1] else None
        rows.append({"what": what, "size": size, "triangles": triangles, "peak_bytes": rss,
                     f"bytes_per_extra_{per}": slope})
        print(f"{what:6s} {size:5d}² {triangles:9,d} triangles  peak {rss / 2**20:7.0f} MiB"
              + (f"  {slope:6.0f} bytes per extra {per}" if slope is not None else ""), flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 1024, 2048, 4096])
    ap.add_argument("--spheres", type=int, nargs="+", default=[100, 400, 800, 1000])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "memory.json")
    a = ap.parse_args(argv)
    rows = []
    for what in ("render", "fit"):
        rows += sweep(what, [(s, 0) for s in a.sizes], "pixel")
    rows += sweep("render", [(256, n) for n in a.spheres], "triangle")
    from bench_render import machine_facts  # noqa: PLC0415

    a.out.write_text(json.dumps({"command": "python experiments/memory.py " +
                                 " ".join(argv or sys.argv[1:]), "machine": machine_facts(),
                                 "rows": rows}, indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "experiments"))
    sys.exit(main())
