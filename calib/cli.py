"""The `calib` command: render, fit and export scene files (DESIGN.md, "The command line")."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _jax_cache() -> None:
    """Persistent XLA compilation cache, so a second `calib fit` skips compiling."""
    import jax

    folder = os.environ.get("CALIB_CACHE", str(Path.home() / ".cache" / "calib" / "jax"))
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)


def _view(scene, view: int) -> int:
    if not 0 <= view < len(scene.views):
        raise ValueError(f"--view {view}: the scene has {len(scene.views)} view(s), "
                         f"valid: 0..{len(scene.views) - 1}")
    return view


def cmd_render(args) -> int:
    from model import load_scene, render, to_uint8

    from .io import write_png

    scene = load_scene(args.scene)
    view = _view(scene, args.view)
    if args.backend == "opengl":
        from model.opengl import render_gl

        img = render_gl(scene, view)
    else:
        img = to_uint8(render(scene, view))
    write_png(args.output, img)
    print(f"wrote {args.output} ({scene.width}x{scene.height}, view {view}, {args.backend})")
    return 0


def cmd_export(args) -> int:
    from .export import export

    path = export(args.scene, args.format, args.output, force=args.force, view=args.view)
    print(f"wrote {path} ({args.format} parameter table of {args.scene}, view {args.view})")
    return 0


DEFAULT_FREE = ("materials.*.ambient", "materials.*.diffuse", "materials.*.specular",
                "materials.*.shininess")


def _table(rep: dict) -> str:
    """The fitted parameter table, as a person reads it."""
    lines = [f"{'parameter':44s} {'value':>9s} {'± s.e.':>9s}   95% interval"]
    for label, e in rep["parameters"].items():
        comps = "rgb" if len(e["value"]) == 3 and label.split(".")[-1].rstrip(")") in (
            "ambient", "diffuse", "specular", "emission") else "xyz"
        for i, v in enumerate(e["value"]):
            name = label if len(e["value"]) == 1 else f"{label}[{comps[i]}]"
            if e["identified"][i] and e["stderr"][i] is not None:
                se = f"{e['stderr'][i]:9.4f}"
                ci = f"[{e['ci_low'][i]:.4f}, {e['ci_high'][i]:.4f}]"
            else:
                se, ci = f"{'—':>9s}", "not identified"
            lines.append(f"{name:44s} {v:9.4f} {se}   {ci}")
    return "\n".join(lines)


def cmd_fit(args) -> int:
    import warnings

    import jax.numpy as jnp
    from tqdm import tqdm

    from model import load_scene

    from .diagnose import diagnose
    from .fit import FitWarning, setup, solve
    from .init import initial_values
    from .io import atomic_write
    from .outliers import MAX_FRACTION, find, refit
    from .report import fitted_scene_text, report, write_report

    scene = load_scene(args.scene)
    targets = None if args.target is None else [args.target]
    prior = None
    if args.prior == "thesis":
        from .presets import thesis_prior

        prior = thesis_prior(scene)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FitWarning)
        problem = setup(scene, args.free or list(DEFAULT_FREE), args.tie, targets=targets,
                        loss=args.loss, reduce=None if not args.full else False,
                        dtype=jnp.float32 if args.float32 else jnp.float64, prior=prior,
                        prior_weight=args.prior_weight)
    for w in caught:
        print(f"calib fit: warning: {w.message}", file=sys.stderr)
    start = None if args.no_init else initial_values(problem)
    bar = tqdm(total=None, desc="fit", unit=" evals", disable=args.quiet or None,
               leave=False)
    # a progress callback is a host callback in the compiled solve, which then cannot come
    # from the cache: pass one only when a bar shows or the convergence plot needs the costs
    show = not bar.disable or args.convergence_plot
    progress = (lambda c: (bar.update(1), bar.set_postfix(cost=f"{c:.4g}"))) if show else None
    result = solve(problem, args.solver, args.max_steps, start=start, progress=progress)
    outliers = None
    if result.success and not args.keep_outliers:
        outliers = find(result)
        result = refit(result, outliers, start, max_steps=args.max_steps, progress=progress)
    bar.close()
    diag = diagnose(result)
    target_files = [v.target for v in scene.views if v.target is not None] if targets is None \
        else targets
    rep = report(result, diag, args.scene, target_files)
    if outliers is not None:
        rep["outliers"] = {"pixels": outliers.pixels, "fraction": outliers.fraction,
                           "threshold_255": 255 * outliers.threshold,
                           "excluded": outliers.excluded}
    if args.report:
        write_report(args.report, rep)
    if args.residual_image or args.convergence_plot:
        from .plots import convergence_plot, residual_image

        if args.residual_image:
            residual_image(result, args.residual_image)
        if args.convergence_plot:
            convergence_plot(result, args.convergence_plot)
    print(_table(rep))
    errs = rep["image_errors"]
    print(f"\nsolver {result.solver}: {result.status} after {result.steps} steps; compile "
          f"{result.compile_s:.1f} s, run {result.run_s:.1f} s")
    print(f"image: RMSE {errs['rmse_255']:.2f}/255, ΔE00 mean {errs['delta_e_mean']:.2f} "
          f"(95th pct {errs['delta_e_p95']:.2f}), SSIM {errs['ssim']:.4f}, saturated "
          f"{errs['saturated_target']:.1%} of target channels")
    if outliers is not None and outliers.pixels:
        what = (f"left out {outliers.pixels} pixels" if outliers.excluded else
                f"kept {outliers.pixels} pixels (more than {MAX_FRACTION:.0%}: the scene, not "
                "some pixels, differs from the target)")
        print(f"outliers: {what} that the fit cannot explain (error > "
              f"{255 * outliers.threshold:.1f}/255, {outliers.fraction:.2%} of the counted "
              "pixels); --residual-image shows where, --keep-outliers keeps them")
    for combo in rep["unidentified"]:
        terms = " ".join(f"{c:+.2f}·{n}" for n, c in combo["combination"])
        print(f"not identifiable (the images cannot tell apart): {terms}")
    for name in rep["no_effect"]:
        print(f"no effect on the images: {name}")
    if not result.success:
        print(f"calib fit: error: the solver did not converge ({result.status}); "
              f"{args.output} not written" + (f", see {args.report}" if args.report else ""),
              file=sys.stderr)
        return 1
    atomic_write(args.output, fitted_scene_text(args.scene, args.output, result, rep))
    print(f"wrote {args.output}" + (f" and {args.report}" if args.report else ""))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="calib", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene file to PNG")
    r.add_argument("scene", type=Path)
    r.add_argument("-o", "--output", type=Path, required=True)
    r.add_argument("--view", type=int, default=0)
    r.add_argument("--backend", choices=("model", "opengl"), default="model",
                   help="the JAX model (default) or real OpenGL through OSMesa")
    r.set_defaults(run=cmd_render)
    f = sub.add_parser("fit", help="fit free constants of a scene to its target image(s)")
    f.add_argument("scene", type=Path)
    f.add_argument("--target", type=Path, help="target image of a one-view scene")
    f.add_argument("--free", action="append", default=[], metavar="PATTERN",
                   help="parameter path pattern to fit, repeatable (default: every "
                        "material's ambient, diffuse, specular and shininess)")
    f.add_argument("--tie", action="append", default=[], metavar="PATTERN",
                   help="the matches share one fitted value, repeatable")
    f.add_argument("-o", "--output", type=Path, required=True, help="FITTED.toml")
    f.add_argument("--report", type=Path, help="REPORT.json")
    f.add_argument("--solver", choices=("lm", "gn", "dogleg", "bfgs"), default="lm")
    f.add_argument("--loss", choices=("rgb", "lab", "robust"), default="rgb")
    f.add_argument("--full", action="store_true",
                   help="per-pixel residual instead of the exact per-triangle reduction")
    f.add_argument("--float32", action="store_true", help="fit in float32 (default float64)")
    f.add_argument("--max-steps", type=int, default=200)
    f.add_argument("--prior", choices=("thesis",),
                   help="pull values toward the thesis' constants (fixes a gauge)")
    f.add_argument("--prior-weight", type=float, default=1e-2)
    f.add_argument("--no-init", action="store_true",
                   help="start from the scene's values as they are (no shininess scan)")
    f.add_argument("--keep-outliers", action="store_true",
                   help="no refit without the pixels the fit cannot explain (calib.outliers)")
    f.add_argument("--residual-image", type=Path, help="PNG of target, fit and residual")
    f.add_argument("--convergence-plot", type=Path, help="PNG of the cost per evaluation")
    f.add_argument("--quiet", action="store_true", help="no progress display")
    f.set_defaults(run=cmd_fit)
    e = sub.add_parser("export", help="write a scene's (fitted) constants as a parameter table",
                       description="Export the lights, materials and light model of a scene "
                       "file (fitted or not) as a C header, TOML, JSON, CSV or Markdown table.")
    e.add_argument("scene", type=Path)
    e.add_argument("--format", choices=("c", "toml", "json", "csv", "md"), required=True)
    e.add_argument("-o", "--output", type=Path, required=True)
    e.add_argument("--force", action="store_true", help="replace an existing output file")
    e.add_argument("--view", type=int, default=0,
                   help="the view whose rig lights are exported (default 0)")
    e.set_defaults(run=cmd_export)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    _jax_cache()
    from model import CameraError, MeshError, SceneError, StateError

    from .io import OutputError

    try:
        return args.run(args)
    except (SceneError, StateError, MeshError, CameraError, OutputError, ValueError) as e:
        print(f"calib {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
