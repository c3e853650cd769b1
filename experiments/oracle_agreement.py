"""Per-scene agreement of the model with real OpenGL (Mesa llvmpipe through OSMesa).

    python experiments/oracle_agreement.py

Renders every scene of examples/oracle.py (those of tests/test_oracle.py) both ways and prints a Markdown table: the
fraction of pixels within 1/255 in every channel, the covered-pixel IoU, interior pixels off
by more than 1/255, and the largest difference (edge pixels) in 1/255.
"""

import sys
import tempfile
from pathlib import Path

import tomli_w

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from examples.oracle import CASES, OPEN_OBJ  # noqa: E402
from model import loads_scene  # noqa: E402
from model.agreement import agreement  # noqa: E402
from model.opengl import render_gl  # noqa: E402

if __name__ == "__main__":
    folder = Path(tempfile.mkdtemp())
    (folder / "open.obj").write_text(OPEN_OBJ)
    print("| scene | within 1/255 | IoU | interior > 1/255 | max diff |")
    print("|---|---:|---:|---:|---:|")
    for name in sorted(CASES):
        scene = loads_scene(tomli_w.dumps(CASES[name]), folder, name)
        a = agreement(scene, render_gl(scene))
        print(f"| {name} | {a.within:.4%} | {a.iou:.4f} | {a.interior_bad} | {a.max_diff} |")
