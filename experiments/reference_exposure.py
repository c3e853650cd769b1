"""The camera exposure of a reference folder, chosen as a photographer would: the brightest
that clips at most 1% of what is shown.

A folder's viewN.png stores L / s (16-bit, linear; s the folder's storage scale, the
`exposure` of references.json), so its radiance is L = s · stored / 65535 and a view with
`exposure = e` in scene.toml is shown as sRGB(clip(e · stored / 65535)). The camera
exposure k scales the radiance: e = s · k. At k = 1 the shown value is the radiance itself,
and on the bright metals much of it is at the display's white, where a clipped GL frame
matches a clipped target for free.

The rule: k = 2^(-j/3) (1/3-stop steps, j >= 0, so k <= 1), the largest such that at most
`CLIP_LIMIT` of the folder's counted display values (every channel of every counted pixel
of every view, rounded to 8 bits) are 255. A display value rounds to 255 when
sRGB(k · L) >= 254.5 / 255, i.e. when k · L >= WHITE, so the fraction needs no image work.

    values = counted_radiance(folder, s)         # (N, 3) L of every counted pixel, all views
    k, j = camera_exposure(np.concatenate(values))
    clipped_fraction(values[0], k)               # one view's share of display values at 255

`expose_written` applies it to a written folder from its stored PNGs alone (no rendering):
experiments/references.py calls it after writing a folder, and `expose_index` for every
committed folder (`references.py --expose-only`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.tables.io import read_png16

CLIP_LIMIT = 0.01
"""The largest share of a folder's counted display values that may be 255."""
STEPS_PER_STOP = 3
MAX_STEPS = 60                                   # 20 stops down: far below any folder's need
WHITE = ((254.5 / 255 + 0.055) / 1.055) ** 2.4
"""The linear value whose sRGB encoding rounds to 255 (sRGB(WHITE) = 254.5 / 255)."""


def clipped_fraction(values: np.ndarray, k: float) -> float:
    """The share of `values` (any shape, linear radiance) whose display value at camera
    exposure k, round(255 · sRGB(clip(k · L))), is 255."""
    values = np.asarray(values, np.float64)
    return float(np.mean(k * values >= WHITE)) if values.size else 0.0


def camera_exposure(values: np.ndarray, limit: float = CLIP_LIMIT) -> tuple[float, int]:
    """(k, j): the largest k = 2^(-j / STEPS_PER_STOP), 0 <= j <= MAX_STEPS, at which at most
    `limit` of `values` (linear radiance, any shape) show as 255."""
    for j in range(MAX_STEPS + 1):
        k = float(2.0 ** (-j / STEPS_PER_STOP))
        if clipped_fraction(values, k) <= limit:
            return k, j
    raise ValueError(f"no camera exposure down to 2^-{MAX_STEPS // STEPS_PER_STOP} clips at "
                     f"most {limit:.0%} of the display values")


def counted_radiance(folder: Path, scale: float) -> list[np.ndarray]:
    """Per view N (viewN.png with maskN.png, N = 0, 1, ... while both exist), the (n, 3)
    radiance scale · stored / 65535 of its counted (mask > 0) pixels."""
    import imageio.v3 as iio

    out = []
    while (folder / f"view{len(out)}.png").exists():
        i = len(out)
        counted = iio.imread(folder / f"mask{i}.png") > 0
        out.append(scale * read_png16(folder / f"view{i}.png")[counted] / 65535.0)
    if not out:
        raise ValueError(f"{folder}: no view0.png")
    return out


def expose_folder(folder: Path, scale: float) -> tuple[dict, list[dict]]:
    """The camera exposure of `folder` (storage scale `scale`) from its stored targets:
    (the folder's record, one record per view), each with the clipped fraction of its
    counted display values at k = 1 and at the chosen k."""
    views = counted_radiance(folder, scale)
    k, j = camera_exposure(np.concatenate(views))
    per_view = [dict(clipped_display_fraction_k1=clipped_fraction(v, 1.0),
                     clipped_display_fraction=clipped_fraction(v, k)) for v in views]
    every = np.concatenate(views)
    return dict(camera_exposure=k, stops=-j / STEPS_PER_STOP, view_exposure=scale * k,
                clipped_display_fraction_k1=clipped_fraction(every, 1.0),
                clipped_display_fraction=clipped_fraction(every, k)), per_view


def expose_written(folder: Path, entry: dict, scene_text) -> dict:
    """Expose a written reference folder: its camera exposure from its stored targets
    (`expose_folder`, storage scale entry["storage_scale"]), then scene.toml =
    scene_text(view exposure s · k) and viewN_srgb.png = round(255 sRGB(clip(s · k ·
    stored / 65535))), the view as the fit shows it. `entry` (the folder's references.json
    record, with "views") gains the records and is returned."""
    import imageio.v3 as iio

    from reference_materials import linear_to_srgb

    record, views = expose_folder(folder, entry["storage_scale"])
    entry.update(record)
    for i, (e, v) in enumerate(zip(entry["views"], views, strict=True)):
        e.update(v)
        shown = linear_to_srgb(record["view_exposure"] * read_png16(folder / f"view{i}.png")
                               / 65535.0)
        iio.imwrite(folder / f"view{i}_srgb.png", np.rint(shown * 255).astype(np.uint8))
    (folder / "scene.toml").write_text(scene_text(record["view_exposure"]))
    return entry


def expose_index(index_path: Path, only, scene_toml, encoding: str) -> None:
    """`references.py --expose-only`: expose every folder of references.json (or those of
    `only`) again from its stored targets, rendering nothing; scene_toml(name, size, view
    exposure) is the folder's scene file. references.json is rewritten, its "encoding" note
    set to `encoding`."""
    import json

    index = json.loads(index_path.read_text())
    for name in [n for n in only or index["folders"] if n != "tiny"]:
        entry = index["folders"][name]
        if "storage_scale" not in entry:      # written before the camera exposure existed
            entry = {"kind": entry["kind"], "storage_scale": entry.pop("exposure"), **entry}
        index["folders"][name] = e = expose_written(
            index_path.parent / name, entry,
            lambda exposure, name=name: scene_toml(name, index["size"], exposure))
        print(f"{name}: storage scale {e['storage_scale']:g}, camera exposure "
              f"{e['camera_exposure']:.4f} ({e['stops']:+.2f} stops), display values at 255 "
              f"{e['clipped_display_fraction_k1']:.2%} -> {e['clipped_display_fraction']:.2%}",
              flush=True)
    index["encoding"] = encoding
    index_path.write_text(json.dumps(index, indent=1) + "\n")
