"""A sphere of known radius placed from its silhouette in a photo, for the scene file.

    python experiments/sphere_placement.py SCENE.toml SILHOUETTE.png --radius R [--view N]
    python experiments/sphere_placement.py --check      # on examples/photos, against the truth

The silhouette (nonzero = the sphere) and the scene's camera for view N (its projection and
gluLookAt) give the sphere's center in the world: the ray through the silhouette's centroid,
at the distance d = R / sin α where tan α = r / f, r = √(area / π) − ½ pixels the silhouette's
radius (the ½ removes the rim of partly covered pixels that a nonzero test counts) and
f = P[1][1] · H / 2 the focal length in pixels. Prints `translate = [x, y, z]` for the
sphere's `[[objects]]` entry (docs/photos.md). A sphere far off the image's center has an
elliptical silhouette whose centroid lies slightly outward of the center's projection: keep
it near the middle of the frame.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from model import load_scene  # noqa: E402


def sphere_center(silhouette: np.ndarray, projection: np.ndarray, modelview: np.ndarray,
                  radius: float) -> np.ndarray:
    """(3,) world center of a sphere of `radius` whose silhouette (H, W) bool the camera
    (projection, modelview (4, 4), GL's) saw; row 0 at the top."""
    h, w = silhouette.shape
    yx = np.argwhere(silhouette) + 0.5                            # pixel centers
    if len(yx) < 5:
        raise ValueError(f"silhouette has {len(yx)} pixels; need a visible sphere")
    cy, cx = yx.mean(0)
    r = np.sqrt(len(yx) / np.pi) - 0.5
    ndc = np.array([2 * cx / w - 1, 1 - 2 * cy / h])
    ray = np.array([ndc[0] / projection[0, 0], ndc[1] / projection[1, 1], -1.0])
    ray /= np.linalg.norm(ray)
    alpha = np.arctan(r / (projection[1, 1] * h / 2))
    eye_point = np.append(radius / np.sin(alpha) * ray, 1.0)
    return (np.linalg.inv(modelview) @ eye_point)[:3]


def check() -> None:
    """The shipped set: the sphere's silhouette as the union over the 12 shots of the pixels
    any light reaches (the left of the two shapes), placed and compared with scene.toml."""
    from calib.tables.io import read_png16

    scene = load_scene(ROOT / "examples" / "photos" / "scene.toml")
    lit = np.zeros((scene.height, scene.width), bool)
    for view in scene.views:
        lit |= (read_png16(view.target) > 0).any(-1)
    from scipy import ndimage

    labels, n = ndimage.label(lit)
    left = min(range(1, n + 1), key=lambda k: np.argwhere(labels == k)[:, 1].mean())
    cam = scene.views[0].camera
    est = sphere_center(labels == left, np.asarray(cam.projection), np.asarray(cam.modelview),
                        0.5)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from light_stage import SPHERE_AT

    dist = np.linalg.norm(np.subtract(SPHERE_AT, cam.eye))
    print(f"placed at {np.round(est, 3).tolist()}, true {SPHERE_AT}: off by "
          f"{np.linalg.norm(est - SPHERE_AT):.3f} m at {dist:.2f} m from the camera")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", type=Path)
    ap.add_argument("silhouette", nargs="?", type=Path)
    ap.add_argument("--radius", type=float)
    ap.add_argument("--view", type=int, default=0)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    if args.check:
        return check()
    if not (args.scene and args.silhouette and args.radius and args.radius > 0):
        ap.error("give SCENE.toml, SILHOUETTE.png and --radius R > 0 (or --check)")
    import imageio.v3 as iio

    scene = load_scene(args.scene)
    if not 0 <= args.view < len(scene.views):
        sys.exit(f"{args.scene}: --view {args.view} is outside 0..{len(scene.views) - 1}")
    image = np.asarray(iio.imread(args.silhouette))
    sil = (image.max(-1) if image.ndim == 3 else image) > 0
    if sil.shape != (scene.height, scene.width):
        sys.exit(f"{args.silhouette}: {sil.shape[1]}x{sil.shape[0]} pixels, the scene's "
                 f"viewport is {scene.width}x{scene.height}")
    cam = scene.views[args.view].camera
    c = sphere_center(sil, np.asarray(cam.projection), np.asarray(cam.modelview), args.radius)
    print(f"translate = [{c[0]:.4f}, {c[1]:.4f}, {c[2]:.4f}]")


if __name__ == "__main__":
    main()
