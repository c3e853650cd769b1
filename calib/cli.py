"""The `calib` command: render, fit and export scene files.

    calib render SCENE.toml -o OUT.png [--view N] [--backend model|opengl] [--compare]
    calib fit SCENE.toml [--target IMG.png] [--free PATTERN]... [--tie PATTERN]... -o FITTED.toml [--report REPORT.json]
              [--nuisance PATTERN]...   (held-out views' own values, fitted per view after the fit)
    calib fit A.toml B.toml ... -o OUTDIR/ [--jobs N] [--scheduler ADDRESS]   (a sweep: calib.sweep)
    calib export SCENE.toml --format c|toml|json|csv|md -o FILE [--force] [--strict]
    calib diff GOLDEN NEW [--tolerances FILE] [--alpha A] [--mode both|tolerance|stats]
               [--format text|json|junit] [-o FILE]          exit 0 same, 1 drift, 2 trouble
    calib check SCENE.toml [--against GOLDEN [--update]] [--images DIR [--update]] [thresholds]

Every expected failure (a bad scene, target, pattern or output) is one line on stderr naming
the file and key, exit status 2; an unexpected one is one line too, exit status 1, with the
traceback under `--debug` or CALIB_DEBUG=1. Nothing is written unless the command succeeds
(a fit that does not converge still writes its --report), and no output may be one of the
command's inputs.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from pathlib import Path


def _jax_cache() -> None:
    """Compiled programs kept in $CALIB_CACHE (default ~/.cache/calib/jax), so a second
    `calib fit` neither traces nor compiles; CALIB_CACHE=off keeps them in the process only."""
    from .solve.programs import use_cache

    folder = os.environ.get("CALIB_CACHE") or str(Path.home() / ".cache" / "calib" / "jax")
    if folder.lower() != "off":
        use_cache(folder)


class UsageError(ValueError):
    """A command-line argument out of its range."""


def _view(scene, view: int) -> int:
    if not 0 <= view < len(scene.views):
        raise UsageError(f"--view {view}: the scene has {len(scene.views)} view(s), "
                         f"valid: 0..{len(scene.views) - 1}")
    return view


def cmd_render(args) -> int:
    import numpy as np

    from model import image, load_scene, prepare, to_uint8

    from .tables.io import check_outputs, write_png

    scene = load_scene(args.scene)
    check_outputs({"-o": args.output}, scene.inputs)
    if args.backend == "opengl" and scene.shade_model == "phong":
        raise UsageError(f"{args.scene}: render.shade_model = \"phong\" (per-fragment "
                         "lighting) exists only in the model; OpenGL 1.x draws \"smooth\" or "
                         "\"flat\": use --backend model")
    if args.compare:
        return _render_comparison(scene, args)
    view = _view(scene, args.view)
    geometry = prepare(scene, view)
    if len(geometry.frags.pixel) == 0:
        p = scene.mesh.positions[scene.mesh.triangles]
        area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
        why = ("every triangle of the mesh has zero area" if not np.any(area > 0) else
               "the mesh lies outside the view or behind the camera")
        print(f"calib render: warning: view {view} covers no pixel ({why}); the image is "
              "the background only", file=sys.stderr)
    if args.backend == "opengl":
        from model.opengl import render_gl

        img = render_gl(scene, view)
    else:
        img = to_uint8(np.asarray(image(geometry, scene.lighting_for(view))))
    write_png(args.output, img)
    print(f"wrote {args.output} ({scene.width}x{scene.height}, view {view}, {args.backend})")
    return 0


def _render_comparison(scene, args) -> int:
    """`calib render --compare`: the comparison picture of every view with a target."""
    from .results.comparison import draw, from_scene

    frame = None
    if args.backend == "opengl":
        from model.opengl import render_gl

        def frame(s, i):
            return render_gl(s, i) / 255.0
    rows = from_scene(scene, frame)
    draw(rows, args.output)
    print(f"wrote {args.output} (target, fit and ΔE00 of view(s) "
          f"{', '.join(str(r.view) for r in rows)}, {args.backend})")
    return 0


def cmd_export(args) -> int:
    from model import load_scene

    from .tables.export import export
    from .tables.io import check_outputs

    from .tables.identified import UnidentifiedWarning

    check_outputs({"-o": args.output}, load_scene(args.scene).inputs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnidentifiedWarning)
        path = export(args.scene, args.format, args.output, force=args.force, view=args.view,
                      strict=args.strict)
    for w in caught:
        print(f"calib export: warning: {w.message}", file=sys.stderr)
    print(f"wrote {path} ({args.format} parameter table of {args.scene}, view {args.view})")
    return 0


def cmd_fit(args) -> int:
    if getattr(args, "joint", False):        # several files, one fit
        from .joint.command import cmd_joint

        return cmd_joint(args)
    if isinstance(args.scene, list):         # from the command line: one fit, or a sweep
        from .sweep.sweep import cmd_sweep, is_sweep

        if is_sweep(args):
            return cmd_sweep(args)
        args.scene, args.output = args.scene[0], Path(args.output)
    import jax.numpy as jnp
    from tqdm import tqdm

    from model import load_scene

    from .fit import fit
    from .problem.params import DEFAULT_FREE
    from .problem.problem import FitWarning
    from .results.record import fitted_scene_text, report, write_report
    from .results.text import fit_text
    from .tables.io import atomic_write, check_outputs

    scene = load_scene(args.scene)
    if args.target is not None and len(scene.views) > 1:
        raise UsageError(f"--target {args.target}: {args.scene} has {len(scene.views)} views; "
                         "--target stands for the target of a one-view scene. Give each view "
                         "its target in its [[views]] entry")
    outputs = {"-o": args.output, "--report": args.report,
               "--residual-image": args.residual_image, "--convergence-plot": args.convergence_plot,
               "--comparison": args.comparison}
    check_outputs(outputs, scene.inputs + ((args.target,) if args.target else ()))
    bar = tqdm(total=None, desc="fit", unit=" evals", disable=args.quiet or None, leave=False)
    # a progress callback is a host callback in the compiled solve, which then cannot come
    # from the cache: pass one only when a bar shows or the convergence plot needs the costs
    show = not bar.disable or args.convergence_plot
    progress = (lambda c: (bar.update(1), bar.set_postfix(cost=f"{c:.4g}"))) if show else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FitWarning)
        result = fit(scene, args.free or DEFAULT_FREE, args.tie,
                     targets=None if args.target is None else [args.target], loss=args.loss,
                     full=args.full, dtype=jnp.float32 if args.float32 else jnp.float64,
                     prior=args.prior, prior_weight=args.prior_weight, solver=args.solver,
                     max_steps=args.max_steps, start=not args.no_init,
                     outliers=not args.keep_outliers, progress=progress,
                     nuisance=args.nuisance)
    bar.close()
    for w in caught:
        if issubclass(w.category, FitWarning):
            print(f"calib fit: warning: {w.message}", file=sys.stderr)
    rep = report(result)
    if not args.quiet:
        print(fit_text(result, rep))
    if args.report:
        write_report(args.report, rep)
    if args.residual_image or args.convergence_plot:
        from .results.plots import convergence_plot, residual_image

        if args.residual_image:
            residual_image(result, args.residual_image)
        if args.convergence_plot:
            convergence_plot(result.solution, args.convergence_plot)
    if args.comparison:
        from .results.comparison import draw, from_fit

        draw(from_fit(result), args.comparison)
    if not result.success:
        why = result.failure or f"the solver did not converge ({result.solution.status})"
        print(f"calib fit: error: {why}; {args.output} not written" +
              (f", see {args.report}" if args.report else ""), file=sys.stderr)
        return 1
    text = fitted_scene_text(result, args.output)
    _check_renders(text, args.output, scene)
    atomic_write(args.output, text)
    if not args.quiet:
        print(f"wrote {args.output}" + (f" and {args.report}" if args.report else ""))
    return 0


def _check_renders(text: str, output: Path, scene) -> None:
    """FitError where the fitted scene file would not load (a fitted value outside what a
    scene file accepts): nothing is written then."""
    from model.scene import SceneError, loads_scene

    from .problem import FitError

    try:
        loads_scene(text, Path(output).parent, str(output))
    except SceneError as e:
        raise FitError(f"the fitted values do not make a valid scene file ({e}); "
                       f"{output} not written") from None


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        """A usage error as one line (argparse prints the usage too)."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    from .check.commands import add_commands

    p = _Parser(prog="calib", description="Render, fit and export OpenGL light and material "
                "constants of scene files.")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("render", help="render a scene file to PNG", parents=[common])
    r.add_argument("scene", type=Path)
    r.add_argument("-o", "--output", type=Path, required=True)
    r.add_argument("--view", type=int, default=0)
    r.add_argument("--backend", choices=("model", "opengl"), default="model",
                   help="the JAX model (default) or real OpenGL through OSMesa")
    r.add_argument("--compare", action="store_true",
                   help="-o gets a comparison picture instead: for every view with a target "
                        "(--view is not used), the target as the fit compares it (encoding "
                        "and exposure applied), the frame and their ΔE00")
    r.set_defaults(run=cmd_render)
    f = sub.add_parser("fit", help="fit free constants of a scene to its target image(s)",
                       parents=[common])
    f.add_argument("scene", type=Path, nargs="+",
                   help="the scene file; several (or -o naming a folder) make a sweep")
    f.add_argument("--target", type=Path, help="target image of a one-view scene")
    f.add_argument("--free", action="append", default=[], metavar="PATTERN",
                   help="parameter path pattern to fit, repeatable (default: every "
                        "material's ambient, diffuse, specular and shininess)")
    f.add_argument("--tie", action="append", default=[], metavar="PATTERN",
                   help="the matches share one fitted value, repeatable; "
                        "'materials.(*).{ambient,diffuse}': one per material")
    f.add_argument("--nuisance", action="append", default=[], metavar="PATTERN",
                   help="a held-out view's own value (views[N].exposure, "
                        "views[N].lights[K].FIELD; views[*] = every held-out view) fitted "
                        "after the fit for that view alone, the shared values held; the "
                        "held-out view is scored both ways; repeatable")
    f.add_argument("-o", "--output", required=True,
                   help="FITTED.toml; OUTDIR/ for a sweep (docs/fitting.md)")
    f.add_argument("--report", type=Path, help="REPORT.json")
    f.add_argument("--solver", choices=("lm", "gn", "dogleg", "bfgs"), default="lm")
    f.add_argument("--loss", choices=("rgb", "lab", "robust"), default="rgb")
    f.add_argument("--full", action="store_true",
                   help="per-pixel residual instead of the exact per-triangle reduction")
    f.add_argument("--float32", action="store_true", help="fit in float32 (default float64)")
    f.add_argument("--max-steps", type=_positive_int, default=200)
    f.add_argument("--prior", choices=("thesis",),
                   help="pull values toward the thesis' constants (fixes a gauge)")
    f.add_argument("--prior-weight", type=_positive_float, default=1e-2)
    f.add_argument("--no-init", action="store_true",
                   help="start from the scene's values as they are (no shininess scan)")
    f.add_argument("--keep-outliers", action="store_true",
                   help="no refit without the pixels the fit cannot explain")
    f.add_argument("--residual-image", type=Path, help="PNG of target, fit and residual")
    f.add_argument("--convergence-plot", type=Path, help="PNG of the cost per evaluation")
    f.add_argument("--comparison", type=Path, metavar="PNG",
                   help="PNG per view: target as the fit compares it, fit, ΔE00 with a scale")
    f.add_argument("--quiet", action="store_true",
                   help="print nothing on stdout (no progress, no table): warnings and errors "
                        "still go to stderr, and the exit status tells the outcome")
    f.add_argument("--joint", action="store_true",
                   help="one fit over every scene file, sharing what they name alike (the "
                        "rig, lights, light model, materials of one name) into -o OUTDIR/")
    f.add_argument("--jobs", type=_positive_int, metavar="N",
                   help="a sweep's fits on N local worker processes (default 1: this process)")
    f.add_argument("--scheduler", metavar="ADDRESS",
                   help="a sweep's fits on the Dask cluster at ADDRESS (or "
                        "$DASK_SCHEDULER_ADDRESS)")
    f.set_defaults(run=cmd_fit)
    e = sub.add_parser("export", help="write a scene's (fitted) constants as a parameter table",
                       parents=[common], description="Export the lights, materials and light model of a scene "
                       "file (fitted or not) as a C header, TOML, JSON, CSV or Markdown table.")
    e.add_argument("scene", type=Path)
    e.add_argument("--format", choices=("c", "toml", "json", "csv", "md"), required=True)
    e.add_argument("-o", "--output", type=Path, required=True)
    e.add_argument("--force", action="store_true", help="replace an existing output file")
    e.add_argument("--view", type=int, default=0,
                   help="the view whose rig lights are exported (default 0)")
    e.add_argument("--strict", action="store_true",
                   help="refuse (exit 2, nothing written) a table with a value the images "
                        "cannot fix; without it such values are exported marked")
    e.set_defaults(run=cmd_export)
    add_commands(sub, common)
    return p


def expected_errors() -> tuple:
    """The error types a user's input can cause: each says what is wrong in one line."""
    from model import CameraError, MeshError, PresetError, SceneError, StateError
    from model.budget import BudgetError

    from .problem import FitError, ParamError, PathError
    from .solve import SolveError
    from .sweep import SweepError
    from .tables import TableError
    from .tables.io import OutputError

    return (SceneError, StateError, MeshError, CameraError, PresetError, FitError, ParamError,
            PathError, SolveError, TableError, OutputError, UsageError, BudgetError, SweepError)


def main(argv=None) -> int:
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:          # a usage error (one line, already printed) or --help
        return e.code if isinstance(e.code, int) else 2
    debug = args.debug or os.environ.get("CALIB_DEBUG", "") not in ("", "0")
    where = f"calib {args.command}"
    try:
        _jax_cache()
        return args.run(args)
    except KeyboardInterrupt:
        print(f"{where}: interrupted; nothing written", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001  (the one guard: every failure is one line)
        if debug:
            raise
        line = " ".join(str(e).split()) or type(e).__name__
        if isinstance(e, expected_errors()):
            print(f"{where}: error: {line}", file=sys.stderr)
            return 2
        if isinstance(e, MemoryError):
            print(f"{where}: error: out of memory ({line}); try a smaller viewport or mesh",
                  file=sys.stderr)
            return 1
        print(f"{where}: internal error: {type(e).__name__}: {line} (run with --debug or "
              "CALIB_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
