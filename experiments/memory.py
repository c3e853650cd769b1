"""What a render and a fit need in memory: peak resident memory per pixel, measured.

    python experiments/memory.py [--sizes 1024 2048 4096] [--out docs/memory.json]

Each measurement runs in a fresh process (so one does not inherit another's high-water mark)
on the thesis building (5,412 triangles) at size²: `calib render` (rasterize, shade, write the
PNG) and `calib fit` of its three materials to the render (one view, 5 steps). The process's
peak resident memory (ru_maxrss) minus that of the same process at the smallest size is the
cost of the extra pixels; bytes per pixel is its slope. model/budget.py uses these figures.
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
what, size, folder = sys.argv[1], int(sys.argv[2]), pathlib.Path(sys.argv[3])
doc = tomllib.loads((pathlib.Path({root!r}) / "examples/thesis/scene.toml").read_text())
doc["viewport"] = {{"width": size, "height": size}}
if what == "fit":
    doc["materials"] = {{m: {{}} for m in doc["materials"]}}
    doc["views"] = [{{"target": "target.png"}}]
(folder / "scene.toml").write_text(tomli_w.dumps(doc))
args = [what, str(folder / "scene.toml"), "-o", str(folder / ("out.png" if what == "render" else "f.toml"))]
if what == "fit":
    args += ["--max-steps", "5", "--quiet", "--no-init", "--keep-outliers"]
code = calib.cli.main(args)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, code)
"""


def peak(what: str, size: int) -> int:
    """Peak resident bytes of one `calib render` or `calib fit` at size² in a new process."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if what == "fit":
            subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT)), "render",
                            str(size), tmp], check=True, capture_output=True)
            (folder / "out.png").rename(folder / "target.png")
        env = {**os.environ, "CALIB_CACHE": str(folder / "cache")}
        p = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT)), what, str(size),
                            tmp], capture_output=True, text=True, env=env)
        rss, code = p.stdout.split()[-2:]
        if code != "0" and not (what == "fit" and code == "1"):
            raise RuntimeError(p.stderr)
        return int(rss)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 1024, 2048, 4096])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "memory.json")
    a = ap.parse_args(argv)
    rows = []
    for what in ("render", "fit"):
        base = None
        for size in a.sizes:
            rss = peak(what, size)
            base = base if base is not None else (rss, size)
            per = (rss - base[0]) / max(size * size - base[1] ** 2, 1)
            rows.append({"what": what, "size": size, "peak_bytes": rss,
                         "bytes_per_extra_pixel": per if size != base[1] else None})
            print(f"{what:6s} {size:5d}²  peak {rss / 2**20:7.0f} MiB"
                  + (f"  {per:6.0f} bytes per extra pixel" if size != base[1] else ""),
                  flush=True)
    a.out.write_text(json.dumps({"command": "python experiments/memory.py " +
                                 " ".join(argv or sys.argv[1:]), "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
