"""Lossy targets: do the 95% intervals of a fit to a JPEG hold the truth?

Each trial draws a truth near a case's nominal values (colors ± 0.03, as
experiments/noise_study.py does), draws it as OpenGL's 8-bit frame (the model's render,
rounded: it agrees with Mesa's pixel for pixel), stores it with Pillow as PNG (lossless, the
control) and as JPEG (quality 80, Pillow's default 4:2:0 chroma subsampling), and fits each
from the nominal values with one compiled solve. A value is covered when the truth lies in its
95% interval. Intervals compared:

- as is       `calib.diagnose`: the larger of σ²(JᵀJ)⁻¹ and the sandwich clustered by
              triangle;
- codec       `calib.results.lossy.codec_intervals`: the codec run again at the fit (the
              file's own quantization tables and subsampling, at `--shifts` offsets of its
              block grid), the fit repeated on each, intervals from their bias and spread.

    python experiments/lossy_study.py [--trials 40] [--quality 80] [--shifts 8]
        [--out docs/lossy_study.json] [--figure docs/figures/lossy_study.png]
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import jax.numpy as jnp
import numpy as np
from noise_study import perturbed
from robustness import SPOT, make_problem

import model  # noqa: F401
from calib import Fit, diagnose, solve
from calib.results import fitted_images
from calib.results.lossy import JpegCodec, codec_intervals
from model import to_uint8

FREE = ["materials.*.ambient", "materials.*.diffuse"]   # 12 values, identifiable


def jpeg(frame: np.ndarray, quality: int) -> tuple[np.ndarray, JpegCodec]:
    """(H, W, 3) uint8 saved by Pillow as a JPEG of `quality` and read back: [0, 1] floats,
    and the file's encoder settings."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="JPEG", quality=quality)
    with Image.open(io.BytesIO(buf.getvalue())) as img:
        decoded = np.asarray(img.convert("RGB")) / 255.0
    return decoded, JpegCodec.of(io.BytesIO(buf.getvalue()))


def study(trials: int, quality: int, shifts: int, seed: int = 0) -> dict:
    t0 = time.perf_counter()
    problem, nominal = make_problem(SPOT, FREE)
    params = problem.params
    labels, bounds = params.labels(), params.bounds()
    rng = np.random.default_rng(seed)
    kinds = ("png", "jpeg")
    err = np.zeros((len(kinds), trials, len(labels)))
    covered = {m: np.zeros(err.shape, bool) for m in ("as is", "codec")}
    width = {m: np.zeros(err.shape) for m in covered}
    codec_rms = np.zeros(trials)
    for t in range(trials):
        truth = perturbed(nominal, labels, bounds, rng)
        frame = np.asarray(to_uint8(fitted_images(problem, params.state(jnp.asarray(truth)))[0]))
        decoded, codec = jpeg(frame, quality)
        codec_rms[t] = 255 * np.sqrt(np.mean((decoded - frame / 255.0) ** 2))
        for k, (y, c) in enumerate(((frame / 255.0, None), (decoded, codec))):
            r = solve(problem.with_targets([y]), start=nominal)
            d = diagnose(r, profile=False)
            err[k, t] = r.values - truth
            covered["as is"][k, t] = (d.ci_low <= truth) & (truth <= d.ci_high)
            width["as is"][k, t] = d.ci_high - d.ci_low
            if c is not None:
                images = fitted_images(r.problem, r.state)
                ci = codec_intervals(Fit(r.problem, r, nominal, d, images), [c], shifts)
                covered["codec"][k, t] = (ci.ci_low <= truth) & (truth <= ci.ci_high)
                width["codec"][k, t] = ci.ci_high - ci.ci_low
        print(f"  trial {t + 1}/{trials} ({time.perf_counter() - t0:.0f} s)", flush=True)
    rows = []
    for k, kind in enumerate(kinds):
        for method in covered:
            if kind == "png" and method == "codec":
                continue
            rows.append(dict(target=kind, intervals=method,
                             coverage=float(covered[method][k].mean()),
                             coverage_per_value=covered[method][k].mean(axis=0).tolist(),
                             median_width=float(np.median(width[method][k])),
                             rmse=np.sqrt(np.mean(err[k] ** 2, axis=0)).tolist()))
    return dict(case="spot", free=FREE, labels=labels, trials=trials, quality=quality,
                shifts=shifts, codec_rms_255=float(codec_rms.mean()), rows=rows,
                seconds=round(time.perf_counter() - t0, 1))


def table(r: dict) -> str:
    lines = ["| target | intervals | truth inside the 95% interval | median width |",
             "|---|---|---:|---:|"]
    for row in r["rows"]:
        lines.append(f"| {row['target']} | {row['intervals']} | {100 * row['coverage']:.0f}% "
                     f"| {row['median_width']:.4f} |")
    return "\n".join(lines)


def figure(r: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    x = np.arange(len(r["labels"]))
    for i, row in enumerate(r["rows"]):
        ax.plot(x + 0.12 * (i - 1), 100 * np.array(row["coverage_per_value"]), "o", ms=4,
                label=f"{row['target']}, {row['intervals']} ({100 * row['coverage']:.0f}%)")
    ax.axhline(95, color="gray", lw=0.8)
    ax.set_xticks(x, [lab.replace("materials.", "") for lab in r["labels"]], rotation=60,
                  fontsize=6)
    ax.set_ylabel("truth inside the 95% interval (%)", fontsize=8)
    ax.set_ylim(0, 102)
    ax.legend(fontsize=6, loc="lower left")
    ax.set_title(f"spot scene, {r['trials']} truths, JPEG quality {r['quality']}", fontsize=9)
    fig.suptitle("python experiments/lossy_study.py", fontsize=7, y=0.005, va="bottom")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--quality", type=int, default=80)
    p.add_argument("--shifts", type=int, default=8,
                   help="offsets of the block grid the codec is simulated at (1..16)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "lossy_study.json")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "lossy_study.png")
    args = p.parse_args(argv)
    r = study(args.trials, args.quality, args.shifts, args.seed)
    figure(r, args.figure)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(r, indent=1) + "\n")
    print(table(r))
    print(f"wrote {args.out} and {args.figure} ({r['seconds']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
