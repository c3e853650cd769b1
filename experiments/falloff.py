"""The rig's falloff against a physical light's, seen in display values.

    python experiments/falloff.py [--folder masonry] [--views 0 1 2]

OpenGL's fixed-function lighting computes display values; a physical point light's radiance
falls off as 1/d² in linear units. The masonry reference (examples/references) is drawn by
the model with the reference's own albedo as the GL material (ambient = diffuse = albedo, no
specular), under the thesis' attenuation rule and under `falloff = "inverse_square"`, and per
shape (sphere, box, cylinder: different distances from the lights) the ratio of the
reference's display values to GL's over the counted pixels is printed. A falloff that matches
the reference's gives the same ratio on every shape; the spread says how far it is from that.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import tomli_w  # noqa: E402

from calib.problem.targets import load_target  # noqa: E402
from model import loads_scene, prepare, render  # noqa: E402

SHAPES = ("sphere", "box", "cylinder")


def shape_of_pixels(scene, view: int) -> np.ndarray:
    """(H, W) int: the trio's shape each pixel shows (0 sphere at x < 0, 1 box at x > 0,
    2 cylinder at x = 0, by the triangle's centroid), -1 for the background."""
    g = prepare(scene, view)
    tri = np.full(scene.width * scene.height, -1)
    tri[np.asarray(g.frags.pixel)] = np.asarray(g.frags.tri)
    tri = tri.reshape(scene.height, scene.width)
    x = scene.mesh.positions[scene.mesh.triangles].mean(1)[:, 0]
    shape = np.select([x < -0.6, x > 0.6], [0, 1], 2)
    return np.where(tri >= 0, shape[np.maximum(tri, 0)], -1)


def ratios(folder: str, falloff: str, albedo, views) -> list[list[float]]:
    """Per view, per shape: mean over channels of Σ reference display / Σ GL display."""
    path = ROOT / "examples" / "references" / folder / "scene.toml"
    doc = tomllib.loads(path.read_text())
    doc["rig"]["falloff"] = falloff
    name = next(iter(doc["materials"]))
    doc["materials"][name] = {"ambient": [*albedo, 1.0], "diffuse": [*albedo, 1.0],
                              "specular": [0.0, 0.0, 0.0, 1.0], "shininess": 0.0}
    scene = loads_scene(tomli_w.dumps(doc), path.parent, str(path))
    out = []
    for v in views:
        gl = np.asarray(render(scene, v), np.float64)
        target = load_target(scene, v)
        ref = target.display(float(scene.views[v].exposure))
        shapes = shape_of_pixels(scene, v)
        out.append([float((ref[m].sum(0) / gl[m].sum(0)).mean())
                    for m in (target.counted & (shapes == s) for s in range(len(SHAPES)))])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", default="masonry")
    ap.add_argument("--albedo", type=float, nargs=3, default=[0.262, 0.095, 0.061],
                    help="the reference's mean albedo (linear), used as GL's material")
    ap.add_argument("--views", type=int, nargs="+", default=[0, 1, 2])
    a = ap.parse_args(argv)
    print(f"| falloff | view | {' | '.join(SHAPES)} | spread (max / min) |")
    print("|---|---:|" + "---:|" * (len(SHAPES) + 1))
    for falloff in ("thesis", "inverse_square"):
        for v, row in zip(a.views, ratios(a.folder, falloff, a.albedo, a.views)):
            print(f"| {falloff} | {v} | " + " | ".join(f"{x:.2f}" for x in row)
                  + f" | {max(row) / min(row):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
