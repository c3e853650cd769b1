"""`calib check SCENE.toml`: the regression checks a renderer's CI runs.

    --against GOLDEN   re-fit SCENE with the options GOLDEN's record holds (free, tie, loss,
                       solver, ...) and compare the fit with it (calib.check.compare); with
                       --update, write the re-fit to GOLDEN instead
    --images DIR       render every view (of each preset on its reference scene, for a preset
                       file) and judge it against DIR/viewN.png (DIR/PRESET/viewN.png); with
                       --update, store the renders there (and DIR/images.json, their
                       provenance) instead
    neither            fit nothing: score the scene's values against its own targets, the
                       held-out views too

Exit status: 0 every check passed, 1 a value drifted or a view failed, 2 trouble (a bad file,
option or golden: one line naming it).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .errors import CheckError
from .thresholds import from_args

MANIFEST = "images.json"
ARTIFACTS = Path("calib-check-artifacts")


def _say(text: str) -> None:
    print(text, flush=True)


def _warn(text: str) -> None:
    print(f"calib check: warning: {text}", file=sys.stderr)


def fit_options(options: dict | None, golden) -> dict:
    """calib.fit.fit's keyword arguments from a record's `options` (missing keys: the
    defaults); CheckError for options a re-fit cannot repeat."""
    import jax.numpy as jnp

    if not options:
        raise CheckError(f"{golden}: its record holds no fit options (written before calib "
                         "0.2.0); re-create it with calib check --against GOLDEN --update")
    if options.get("prior") == "state" or options.get("start") == "values":
        raise CheckError(f"{golden}: fitted with a prior or start values given in Python; "
                         "calib check can repeat only fits the command line can run")
    if options.get("joint"):
        raise CheckError(f"{golden}: one file's part of a joint fit (with "
                         f"{', '.join(options['joint'])}); a re-fit of one file alone is "
                         "another fit. Repeat the joint: calib fit FILES... --joint -o OUTDIR/")
    if options.get("targets") == "given":
        _warn(f"{golden} was fitted to targets given apart from the scene; the re-fit uses "
              "the scene's own targets")
    keys = ("free", "tie", "loss", "full", "prior", "prior_weight", "solver", "max_steps",
            "start", "outliers", "profile", "nuisance")
    kwargs = {k: options[k] for k in keys if k in options}
    if "dtype" in options:
        kwargs["dtype"] = jnp.float32 if options["dtype"] == "float32" else jnp.float64
    return kwargs


def _writable(path: Path) -> None:
    """OutputError for an existing file that is read-only (by its mode, even for root)."""
    from ..tables.io import OutputError

    if path.exists() and (not os.access(path, os.W_OK) or not path.stat().st_mode & 0o222):
        raise OutputError(f"{path}: is read-only; not updated (the old file is untouched)")


def refit(scene_path, golden, tolerances=None, alpha=0.05, mode="both", update=False):
    """Re-fit `scene_path` with golden's options. Returns (the Fit, its Comparison with the
    golden, or None after `update` wrote the golden)."""
    from model import load_scene

    from ..fit import fit
    from ..results.record import fitted_scene_text, report
    from ..tables.io import atomic_write, check_outputs
    from ..tables.record import read_record, report_record
    from .compare import compare

    golden = Path(golden)
    scene = load_scene(scene_path)
    record = read_record(golden) if golden.exists() or not update else None
    kwargs = fit_options(record["options"], golden) if record is not None else {}
    if update:
        check_outputs({"--against": golden}, scene.inputs)
        _writable(golden)
    result = fit(scene, **kwargs)
    rep = report(result)
    if not update:
        return result, compare(record, report_record(rep, f"re-fit of {scene_path}"),
                               tolerances=tolerances, alpha=alpha, mode=mode)
    if not result.success:
        raise CheckError(f"{scene_path}: the re-fit did not converge "
                         f"({result.solution.status}); {golden} not updated")
    text = (json.dumps(rep, indent=2) + "\n" if golden.suffix.lower() == ".json"
            else fitted_scene_text(result, golden))
    atomic_write(golden, text)
    return result, None


def _refit_command(args) -> int:
    from .compare import _check_settings

    _check_settings(args.alpha, args.mode)
    result, c = refit(args.scene, args.against, args.tolerances, args.alpha, args.mode,
                      args.update)
    if c is None:
        _say(f"updated {args.against} from a re-fit of {args.scene}")
        return 0
    if not result.success:
        _warn(f"the re-fit did not converge ({result.solution.status})")
    from .formats import emit

    emit(c, args.format, args.output)
    return 0 if c.ok and result.success else 1


def _render(scene, i: int, backend: str):
    import numpy as np

    from model import image, prepare, to_uint8

    if backend == "opengl":
        from model.opengl import render_gl

        return render_gl(scene, i)
    return to_uint8(np.asarray(image(prepare(scene, i), scene.lighting_for(i))))


def _report_views(views: list, thresholds, artifacts: Path | None, images: dict) -> int:
    """Print each ViewCheck; write the failing ones' images (images: name -> (obtained,
    expected)) under `artifacts`; 1 if any failed, else 0."""
    from .images import write_artifacts

    failed = [v for v in views if not v.ok]
    for v in views:
        _say(v.line())
    if failed and artifacts is not None:
        for v in failed:
            write_artifacts(v, *images[v.name], artifacts, thresholds)
            for path in v.artifacts:
                _say(f"  wrote {path}")
    _say(f"{len(failed)} of {len(views)} views failed; {thresholds.describe()}")
    return 1 if failed else 0


def _manifest(backend: str) -> dict:
    from ..tables.record import provenance

    gl = None
    if backend == "opengl":
        from model.opengl import gl_strings

        gl = gl_strings()
    return {"backend": backend, "provenance": provenance(gl)}


def _store(folder: Path, renders: dict, manifest: dict) -> int:
    """Write the renders (path -> uint8 image) and the manifest (with their sha256), each
    file atomically, after checking that none of them is read-only."""
    from ..tables.io import atomic_write, write_png
    from ..tables.record import sha256

    for path in [*renders, folder / MANIFEST]:
        _writable(path)
    stored = {}
    for path, image in renders.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_png(path, image)
        stored[str(path.relative_to(folder))] = sha256(path)
    atomic_write(folder / MANIFEST, json.dumps({**manifest, "images": stored}, indent=2) + "\n")
    _say(f"stored {len(stored)} images and {MANIFEST} in {folder}")
    return 0


def _images_command(args, thresholds) -> int:
    from ..tables.io import read_image
    from .images import score
    from .subjects import subjects

    folder, found = Path(args.images), subjects(args.scene)
    single = len(found) == 1 and found[0].label == Path(args.scene).stem
    here = _manifest(args.backend)
    views, pairs, renders = [], {}, {}
    for s in found:
        sub = folder if single else folder / s.label
        for i in range(len(s.scene.views)):
            path = sub / f"view{i}.png"
            obtained = _render(s.scene, i, args.backend)
            name = f"{s.label} view {i}"
            if args.update:
                renders[path] = obtained
                continue
            if not path.is_file():
                raise CheckError(f"{path}: no stored image for {name}; run calib check "
                                 f"{args.scene} --images {folder} --update to store it")
            try:
                expected = read_image(path, s.scene.width, s.scene.height, "stored image").rgb
            except ValueError as e:
                raise CheckError(str(e)) from None
            views.append(score(name, obtained, expected, thresholds=thresholds))
            pairs[name] = (obtained, expected)
    if args.update:
        return _store(folder, renders, here)
    if (folder / MANIFEST).is_file():
        from .provenance import differences

        then = json.loads((folder / MANIFEST).read_text())
        if then.get("backend") != args.backend:
            _warn(f"the stored images were rendered by {then.get('backend')}, these by "
                  f"{args.backend}")
        for line in differences({"provenance": then.get("provenance")},
                                {"provenance": here["provenance"]}):
            _warn(line.replace("(golden)", "(stored)"))
    return _report_views(views, thresholds, args.artifacts or ARTIFACTS, pairs)


def score_targets(scene, label: str, thresholds):
    """ViewChecks of `scene`'s values against its own targets (held-out views too), and
    {name: (obtained, expected)} for the artifacts."""
    from ..problem import make_state
    from ..problem.targets import load_target
    from ..results.images import view_image
    from .images import score

    # one compiled program per view geometry (the fit's own, shared by scenes that share a
    # mesh and cameras, as the reference folders do), not the model's op-by-op render
    state, views, pairs = make_state(scene), [], {}
    for i, view in enumerate(scene.views):
        if view.target is None:
            continue
        target = load_target(scene, i)
        obtained, _ = view_image(scene, i, state)
        expected = target.display(float(state.views[i].exposure))
        name = f"{label} view {i}" + (" (held out)" if view.holdout else "")
        views.append(score(name, obtained, expected, target.counted, thresholds))
        pairs[name] = (obtained, expected)
    return views, pairs


def _score_command(args, thresholds) -> int:
    from .subjects import subjects

    views, pairs = [], {}
    for s in subjects(args.scene):
        v, p = score_targets(s.scene, s.label, thresholds)
        views += v
        pairs.update(p)
    if not views:
        raise CheckError(f"{args.scene}: no view has a target to score against; give "
                         "--images DIR or --against GOLDEN")
    return _report_views(views, thresholds, args.artifacts, pairs)


def run_check(args) -> int:
    """The `calib check` command (the module docstring)."""
    thresholds = from_args(args)
    if args.against is not None and args.images is not None:
        raise CheckError("--against and --images: give one (run calib check twice for both)")
    if args.against is not None:
        return _refit_command(args)
    if args.format != "text" or args.output is not None or args.tolerances is not None:
        raise CheckError("--format, -o and --tolerances compare fitted values: they need "
                         "--against GOLDEN")
    if args.images is not None:
        return _images_command(args, thresholds)
    if args.update:
        raise CheckError("--update needs --against GOLDEN or --images DIR: it rewrites one "
                         "of them")
    return _score_command(args, thresholds)
