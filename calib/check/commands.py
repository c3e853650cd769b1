"""The `calib diff` and `calib check` commands (calib.cli adds them to `calib`):

    calib diff GOLDEN NEW [--tolerances FILE] [--alpha A] [--mode both|tolerance|stats]
               [--format text|json|junit] [-o FILE]          exit 0 same, 1 drift, 2 trouble
    calib check SCENE.toml [--against GOLDEN [--update]] [--images DIR [--update]] [thresholds]

Their arguments are checked here; their failures are the CLI's one-line errors (CheckError,
RecordError and OutputError: exit 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .thresholds import add_threshold_options


def cmd_diff(args) -> int:
    from .compare import compare
    from .formats import emit

    result = compare(args.golden, args.new, tolerances=args.tolerances, alpha=args.alpha,
                     mode=args.mode)
    emit(result, args.format, args.output)
    if args.output is None and args.format != "text":
        print(result.summary, file=sys.stderr)
    return 0 if result.ok else 1


def cmd_check(args) -> int:
    from .rerun import run_check

    return run_check(args)


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"{text} must lie in (0, 1)")
    return value


def _compare_options(parser) -> None:
    parser.add_argument("--tolerances", type=Path, metavar="FILE",
                        help='TOML of path patterns: "materials.*.shininess" = { rtol = 0.01 }')
    parser.add_argument("--alpha", type=_fraction, default=0.05,
                        help="family-wise significance level of the Holm-corrected z-scores "
                             "(default 0.05)")
    parser.add_argument("--mode", choices=("both", "tolerance", "stats"), default="both",
                        help="a component drifts when beyond tolerance and significant "
                             "(both, default), or by either alone")
    parser.add_argument("--format", choices=("text", "json", "junit"), default="text")
    parser.add_argument("-o", "--output", type=Path, help="write the comparison here (in "
                        "--format; the text table still goes to stdout)")


def add_commands(sub, common) -> None:
    """The `diff` and `check` subcommands, added to the `calib` parser's subparsers `sub`."""
    d = sub.add_parser("diff", help="compare two fits (FITTED.toml or REPORT.json): exit 0 "
                       "same, 1 drift, 2 trouble", parents=[common])
    d.add_argument("golden", type=Path, help="the golden FITTED.toml or REPORT.json")
    d.add_argument("new", type=Path, help="the new FITTED.toml or REPORT.json")
    _compare_options(d)
    d.set_defaults(run=cmd_diff)
    c = sub.add_parser("check", help="re-fit a scene and compare with a golden, or score a scene "
                       "(or preset file) against its targets or stored images", parents=[common])
    c.add_argument("scene", type=Path, help="SCENE.toml, or a preset file (presets_measured.toml)")
    c.add_argument("--against", type=Path, metavar="GOLDEN",
                   help="re-fit with the golden's recorded options and compare with it")
    c.add_argument("--images", type=Path, metavar="DIR",
                   help="compare every view's render with the stored DIR/viewN.png "
                        "(DIR/PRESET/viewN.png for a preset file)")
    c.add_argument("--artifacts", type=Path, metavar="DIR", help="where the expected, obtained "
                   "and difference images of failing views go (with --images, default "
                   "calib-check-artifacts; when scoring, only if given)")
    c.add_argument("--update", action="store_true",
                   help="rewrite the golden (or the stored images) instead of comparing")
    c.add_argument("--backend", choices=("model", "opengl"), default="model",
                   help="render --images views with the JAX model (default) or real OpenGL")
    _compare_options(c)
    add_threshold_options(c)
    c.set_defaults(run=cmd_check)
