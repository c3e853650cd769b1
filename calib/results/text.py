"""What `calib fit` prints: the fitted parameter table as a person reads it (tied values as one
line, small values in significant digits), the solver's stages, image errors, outliers, notes
and what the images cannot identify.

    print(fit_text(result, report(result)))
"""

from __future__ import annotations

from .outliers import MAX_FRACTION


def number(x: float) -> str:
    """A value as a person reads it: 4 decimals where that shows it, else 4 significant
    digits (1e-30 is not 0.0000)."""
    return f"{x:.4f}" if x == 0 or 1e-3 <= abs(x) < 1e5 else f"{x:.4g}"


def tied_name(paths: list) -> str:
    """One line's name for a group of tied paths: the path with the indices or names that
    differ as `*`, fields that differ listed in braces, and how many it ties
    (`views[*].exposure (6 tied)`, `materials.wood.{ambient,diffuse} (2 tied)`)."""
    from ..problem.paths import ParamPath

    if len(paths) == 1:
        return paths[0]
    ps = [ParamPath.parse(p) for p in paths]
    first = ps[0]
    owner = first.owner if len({p.owner for p in ps}) == 1 else "*"
    names = list(dict.fromkeys(p.name for p in ps))
    text = str(ParamPath(first.kind, owner, first.name, first.back))
    if len(names) > 1:
        text = text[:-len(first.name)] + "{" + ",".join(names) + "}"
    return f"{text} ({len(ps)} tied)"


def parameter_lines(rep: dict) -> str:
    """The fitted parameter table, as a person reads it."""
    from ..problem.paths import ParamPath

    rows = []
    for e in rep["parameters"].values():
        letters = ParamPath.parse(e["paths"][0]).field.component_names()
        name = tied_name(e["paths"])
        for i, v in enumerate(e["value"]):
            label = name if len(e["value"]) == 1 else f"{name}[{letters[i]}]"
            if e["identified"][i] and e["stderr"][i] is not None:
                se = number(e["stderr"][i])
                ci = f"[{number(e['ci_low'][i])}, {number(e['ci_high'][i])}]"
            else:
                se, ci = "—", "not identified"
            rows.append((label, number(v), se, ci))
    width = max([len("parameter")] + [len(r[0]) for r in rows])
    lines = [f"{'parameter':{width}s} {'value':>10s} {'± s.e.':>10s}   95% interval"]
    lines += [f"{n:{width}s} {v:>10s} {se:>10s}   {ci}" for n, v, se, ci in rows]
    return "\n".join(lines)


_SAID = {"successful": "successful", "max_steps_reached": "stopped at its step limit",
         "nonlinear_max_steps_reached": "stopped at its step limit",
         "not_stationary": "stopped where one value alone would still lower the cost"}


def solver_line(sol) -> str:
    """What the solver(s) did: one solve, or LM stopped at its step limit and L-BFGS-B on
    from there, or several starts."""
    times = f"compile {sol.compile_s:.1f} s, run {sol.run_s:.1f} s"
    if len(sol.stages) == 1:
        return (f"solver {sol.solver}: {_SAID.get(sol.status, sol.status)} after {sol.steps} "
                f"steps; {times}")
    said = [" ".join(_SAID.get(w, w) for w in st.split(" ")) for st in sol.stages]
    return f"solver {'; then '.join(said)} ({sol.steps} steps in all); {times}"


def errors_line(e: dict) -> str:
    light = f", highlight {e['delta_e_highlight']:.2f}" if "delta_e_highlight" in e else ""
    return (f"RMSE {e['rmse_255']:.2f}/255, ΔE00 mean {e['delta_e_mean']:.2f} (95th pct "
            f"{e['delta_e_p95']:.2f}{light}), SSIM {e['ssim']:.4f}")


def nuisance_line(i: int, n) -> str:
    """A held-out view's score with its nuisance values fitted (calib.results.nuisance), under
    its score with the shared values only."""
    values = ", ".join(f"{label} {number(v)}" for label, v in n.fitted().items())
    said = "" if n.success else \
        f" (no fit: {n.failure or _SAID.get(n.solution.status, n.solution.status)})"
    return f"  with its own {values}{said}: {errors_line(n.errors)}"


def fit_text(result, rep: dict) -> str:
    """What `calib fit` prints of a Fit and its report (calib.results.record.report): the
    parameter table, the solver's stages, image errors, outliers, notes and what the images
    cannot identify."""
    sol = result.solution
    lines = [parameter_lines(rep)]
    add = lines.append
    errs = rep["image_errors"]
    add("\n" + solver_line(sol))
    add(f"image: {errors_line(errs)}, saturated {errs['saturated_target']:.1%} of target channels")
    for i, e in result.holdout.items():
        add(f"held-out view {i}: {errors_line(e)}")
        if i in result.holdout_nuisance:
            add(nuisance_line(i, result.holdout_nuisance[i]))
    add("  (errors: the fitted frame rounded to 8 bits, as GL writes it, against the target "
        "as the fit displays it, on the counted pixels; against a float target the rounding "
        "alone is RMSE 0.29/255)")
    o = result.outliers
    if o is not None and o.pixels:
        if o.excluded:
            what, hint = f"left out {o.pixels} pixels", "; --keep-outliers keeps them"
        else:
            what, hint = (f"kept {o.pixels} pixels (more than {MAX_FRACTION:.0%}: the scene, "
                          "not some pixels, differs from the target)"), ""
        add(f"outliers: {what} that the fit cannot explain (error > "
              f"{255 * o.threshold:.1f}/255, {o.fraction:.2%} of the counted "
              f"pixels); --residual-image shows where{hint}")
    for note in result.notes:
        add(f"note: {note}")
    for name in result.diagnosis.at_bound:
        add(f"not identified: {name} (on its bound with no standard error: the images "
              "would move it past its range, or the fit is exact)")
    for combo in rep["unidentified"]:
        terms = " ".join(f"{c:+.2f}·{n}" for n, c in combo["combination"])
        add(f"not identifiable (the images cannot tell apart): {terms}")
    for name in rep["flat_profile"]:
        add(f"not identified: {name} (the cost is flat along it within the noise: a "
              "highlight no vertex sees; subdivide the mesh, or hold it)")
    for name in rep["no_effect"]:
        add(f"no effect on the images: {name}")
    return "\n".join(lines)
