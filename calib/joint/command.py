"""`calib fit A.toml B.toml ... --joint -o OUTDIR/`: one fit over every file, what they name
alike shared (calib.joint.fit), its record in OUTDIR:

    OUTDIR/<name>.fitted.toml    each file with the joint's values in place (renders as fitted)
    OUTDIR/<name>.report.json    each file's part of the fit (calib fit's REPORT.json)
    OUTDIR/joint.report.json     the joint vector: values, uncertainty, status, the files
    OUTDIR/results.csv           one row per file and parameter component (a sweep's columns)

Names are a sweep's (calib.sweep.plan.names). OUTDIR must be new, empty, or hold an earlier
joint fit of the same files (its files are replaced). Every file is written whole or not at
all; on a failed fit the reports are written, the fitted scenes are not, and the exit status
is 1.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from ..sweep.folder import COLUMNS, table_row
from ..sweep.plan import SweepError, names
from ..sweep.task import rows

REPORT = "joint.report.json"
# calib fit's options a joint fit does not take (what each would need is per file)
NOT_JOINT = {"target": "--target", "nuisance": "--nuisance", "prior": "--prior",
             "jobs": "--jobs", "scheduler": "--scheduler", "report": "--report",
             "residual_image": "--residual-image", "convergence_plot": "--convergence-plot",
             "comparison": "--comparison"}


def _refuse_options(args) -> None:
    for key, option in NOT_JOINT.items():
        if getattr(args, key, None):
            raise SweepError(f"{option}: not an option of a joint fit (--joint); leave it out")
    if len(args.scene) < 2:
        raise SweepError("--joint fits two or more scene files as one; give them all")


def check_outdir(outdir: Path, scenes: list[Path]) -> None:
    """SweepError unless OUTDIR is new, empty, or an earlier joint fit of these files."""
    if outdir.exists() and not outdir.is_dir():
        raise SweepError(f"-o {outdir}: is a file; a joint fit writes a folder (OUTDIR/)")
    if not outdir.is_dir() or not any(outdir.iterdir()):
        return
    try:
        earlier = json.loads((outdir / REPORT).read_text())["scenes"]
    except (OSError, ValueError, KeyError, TypeError):
        raise SweepError(f"-o {outdir}: holds other files; give a new or empty folder") from None
    if earlier != [str(p) for p in scenes]:
        raise SweepError(f"-o {outdir}: holds the joint fit of other files ({', '.join(earlier)});"
                         " give a new or empty folder")


def joint_report(joint, labels: list[str]) -> dict:
    """joint.report.json's content: the files, the joint vector and its diagnosis."""
    from ..results.errors import summary
    from ..results.record import now, parameter_table, provenance
    from .. import __version__

    sol, d = joint.solution, joint.diagnosis
    return {"toolkit": __version__, "date": now(), "provenance": provenance(),
            "scenes": joint.options["joint"], "names": labels, "options": joint.options,
            "solver": {"name": sol.solver, "status": sol.status, "success": sol.success,
                       "steps": sol.steps, "cost_start": sol.start_cost, "cost": sol.cost,
                       "stages": sol.stages, **({"failure": joint.failure} if joint.failure
                                                else {})},
            "seconds": {"compile": sol.compile_s, "run": sol.run_s},
            "parameters": parameter_table(joint), "unidentified": d.unidentified,
            "no_effect": d.no_effect, "flat_profile": d.flat, "notes": joint.notes,
            "files": [{"name": n, "scene": s, "image_errors": summary(p.diagnosis.views),
                       **({"holdout_errors": summary(list(p.holdout.values()))}
                          if p.holdout else {})}
                      for n, s, p in zip(labels, joint.options["joint"], joint.parts)]}


def cmd_joint(args) -> int:
    import time

    import jax.numpy as jnp

    from model import load_scene

    from ..problem.params import DEFAULT_FREE
    from ..results.record import fitted_scene_text, report, write_report
    from ..results.text import fit_text
    from ..tables.io import atomic_write
    from .fit import fit_joint

    _refuse_options(args)
    paths = [Path(p).absolute() for p in args.scene]
    for p in paths:
        if not p.is_file():
            raise SweepError(f"{p}: no such scene file; nothing was fitted")
    labels = names(paths)
    outdir = Path(args.output).absolute()
    check_outdir(outdir, paths)
    scenes = [load_scene(p) for p in paths]
    t0 = time.time()
    joint = fit_joint(scenes, args.free or DEFAULT_FREE, args.tie, loss=args.loss,
                      full=args.full, dtype=jnp.float32 if args.float32 else jnp.float64,
                      solver=args.solver, max_steps=args.max_steps, start=not args.no_init,
                      outliers=not args.keep_outliers)
    seconds = time.time() - t0
    texts = {}
    if joint.success:
        from ..cli import _check_renders

        for name, part in zip(labels, joint.parts):
            out_path = outdir / f"{name}.fitted.toml"
            texts[name] = fitted_scene_text(part, out_path)
            _check_renders(texts[name], out_path, part.scene)
    outdir.mkdir(parents=True, exist_ok=True)
    table = io.StringIO()
    out = csv.DictWriter(table, COLUMNS, lineterminator="\n")
    out.writeheader()
    for name, part in zip(labels, joint.parts):
        rep = {**report(part), "joint": {"scenes": joint.options["joint"], "report": REPORT}}
        if not args.quiet:
            print(f"== {name} ({part.scene.path}): its part of the joint fit ==\n"
                  + fit_text(part, rep) + "\n")
        write_report(outdir / f"{name}.report.json", rep)
        for row in rows(rep):
            out.writerow(table_row(name, row, joint.solution.status, seconds, joint.failure))
        if name in texts:
            atomic_write(outdir / f"{name}.fitted.toml", texts[name])
    atomic_write(outdir / "results.csv", table.getvalue())
    write_report(outdir / REPORT, joint_report(joint, labels))
    if not args.quiet:
        print(f"joint fit of {len(scenes)} files: {joint.solution.status}, "
              f"{joint.solution.steps} steps, {seconds:.1f} s; wrote {outdir}")
    if not joint.success:
        why = joint.failure or f"the solver did not converge ({joint.solution.status})"
        print(f"calib fit: error: {why}; no fitted scene written, see {outdir / REPORT}",
              file=sys.stderr)
        return 1
    return 0
