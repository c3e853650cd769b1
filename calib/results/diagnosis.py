"""What a fit can and cannot tell: identifiability, uncertainty, saturation, image errors.

At the fitted values v̂ the residual's Jacobian J (rows × n, in physical units) gives

- identifiability: with columns scaled to unit norm, J = U Σ Vᵀ; a direction whose singular
  value is below `rtol`·σ_max changes no image (a gauge: e.g. a light's diffuse times a
  material's diffuse). It is reported as the combination Σ v_j·name_j of the parameters it
  moves. A column of (almost) zero norm is a parameter with no effect on the images at all.
- uncertainty: σ² = RSS / (N − p) from the N counted pixel channels, Cov = σ² (JᵀJ)⁺ on the
  identified subspace. Pixel errors are not independent, though: a Gouraud triangle's pixels
  are set by three vertex colors, and on a flat-lit face every pixel rounds to 8 bits the same
  way. So Cov is also estimated cluster-robustly, one cluster per triangle (the sandwich
  B M B with B = (JᵀJ)⁺ and M = Σ_t s_t s_tᵀ of the triangles' scores s_t = J_tᵀ r_t, which
  the reduced rows give exactly), and each standard error is the larger of the two. The 95%
  interval is v̂ ± 1.96·se, cut to the value's bounds (a color stays in [0, 1]).
- globally, along each free shininess: these are local (linearized) statements, and a
  highlight that no vertex sees leaves the cost flat in the shininess far from the fit (a
  narrow highlight between vertices looks like none at all). The profile of the cost along
  the shininess, its face's colors re-fitted at each value (calib.solve.start), shows it: the
  values that a likelihood-ratio test keeps form the profile interval: Δcost ≤ χ²(0.95, p) σ²
  deff on all the face's pixels, with p the number of free values (the simultaneous
  threshold of Raue et al. 2009, Bioinformatics 25:1923: conservative, as it must be where
  an 8-bit target rounds neighboring pixels alike and pixel errors are not independent) and
  deff the design effect of the robust variance over the plain one. Where it spans
  the whole grid (1 to 128) the shininess is not identified, nor is its face's specular color
  (its size trades with a highlight's width no pixel shows); elsewhere the interval grows to
  the profile's, and the face's colors to the range of their re-fitted values in it.
- saturation: clamped colors carry no gradient; the fraction of counted pixel channels at 0 or
  1 is reported for the target and for the fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..problem.encoded import slot_rows
from ..solve import linearize, profiles
from .errors import image_errors

Z95 = 1.959963984540054


@dataclass(slots=True)
class Diagnosis:
    """What a fit can and cannot tell, as `diagnose` returns it (docs/api.md).

    Fields (n = the number of free values):
        labels: n names, e.g. "materials.steel.diffuse[r]", in the fit's value order.
        values: (n,) the fitted physical values.
        stderr: (n,) standard errors (the larger of σ²(JᵀJ)⁺ and the sandwich clustered by
            triangle); NaN where not identified.
        ci_low, ci_high: (n,) the 95% interval (widened to a shininess' profile interval,
            cut to the value's bounds); NaN where not identified.
        identified: (n,) bool: the images fix the value.
        singular_values: the singular values of the column-scaled Jacobian, largest first.
        unidentified: [{"strength": σ/σ_max, "combination": [[label, weight], ...]}] per
            direction the images cannot see (a gauge).
        no_effect: labels of the values that change no counted pixel.
        sigma2: σ² = RSS / dof, the residual variance per pixel channel.
        dof: degrees of freedom, counted pixel channels minus n (at least 1).
        views: per fitted view, its image errors {"rmse_255", "delta_e_mean", "delta_e_p95",
            "ssim", "saturated_target", "saturated_fit", "pixels"} (empty without images).
        flat: labels of the shininess values whose cost profile is flat within the noise
            (not identified, with their faces' specular).
        profiles: {label: {"shininess": grid, "delta": Δcost/σ²}} the cost profile along
            each free shininess.
        at_bound: labels of the values on a bound with no standard error (a perfect fit, or
            a value the cost pushes past its range), never called identified."""

    labels: list
    values: np.ndarray
    stderr: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    identified: np.ndarray
    singular_values: np.ndarray
    unidentified: list
    no_effect: list
    sigma2: float
    dof: int
    views: list
    flat: list
    profiles: dict
    at_bound: list = field(default_factory=list)


def identifiability(J: np.ndarray, labels: list, rtol: float = 1e-6):
    """(singular values, identified mask, unidentified combinations, no-effect labels)."""
    norms = np.linalg.norm(J, axis=0)
    dead = norms <= 1e-9 * max(norms.max(), 1e-300)
    Js = J[:, ~dead] / norms[~dead]
    _, s, Vt = np.linalg.svd(Js, full_matrices=False) if Js.size else (None, np.zeros(0), np.zeros((0, 0)))
    live = np.flatnonzero(~dead)
    identified = ~dead
    combos = []
    for sv, v in zip(s, Vt):
        if sv >= rtol * s[0]:
            continue
        big = np.flatnonzero(np.abs(v) > 0.1)
        identified[live[big]] = False
        order = big[np.argsort(-np.abs(v[big]))]
        combos.append({"strength": float(sv / s[0]),
                       "combination": [[labels[live[j]], round(float(v[j]), 4)] for j in order]})
    return s, identified, combos, [labels[j] for j in np.flatnonzero(dead)]


def row_clusters(problem) -> np.ndarray:
    """(rows,) the triangle (cluster) of every residual row, numbered across views; prior
    rows are clusters of their own."""
    out, offset = [], 0
    for view in problem.views:
        if problem.reduce:
            ids = np.repeat(np.arange(len(view.corner)), slot_rows(view) * 3)
        else:
            tri = np.asarray(view.geometry.frags.tri)[np.asarray(view.sel)]
            _, ids = np.unique(tri, return_inverse=True)
            ids = np.repeat(ids, 3)
        out.append(ids + offset)
        offset += int(ids.max()) + 1 if len(ids) else 0
    if problem.prior is not None:
        out.append(offset + np.arange(len(problem.prior[0])))
    return np.concatenate(out)


def _local_stderr(problem, J, r, values, identified, sigma2, n_obs, dof):
    """(standard errors, design effects) on the identified columns: the larger of σ²(JᵀJ)⁺
    and the cluster-robust sandwich (one cluster per triangle), and their ratio, at least 1
    (how much the pixels' correlation inflates a variance; 1 where not identified)."""
    se, deff = np.full(len(values), np.nan), np.ones(len(values))
    keep = np.flatnonzero(identified)
    if not len(keep):
        return se, deff
    norms = np.linalg.norm(J[:, keep], axis=0)
    Jk = J[:, keep] / norms                       # scaled: weak directions stay in
    bread = np.linalg.pinv(Jk.T @ Jk, rcond=1e-12) / np.outer(norms, norms)
    Jk = J[:, keep]
    clusters = row_clusters(problem)
    scores = np.zeros((clusters.max() + 1, len(keep)))
    np.add.at(scores, clusters, Jk * r[:, None])
    g = len(np.unique(clusters))
    meat = scores.T @ scores * (g / max(g - 1, 1)) * ((n_obs - 1) / dof)
    robust = np.diag(bread @ meat @ bread)
    naive = sigma2 * np.diag(bread)
    se[keep] = np.sqrt(np.clip(np.maximum(naive, robust), 0, None))
    deff[keep] = np.maximum(robust / np.where(naive > 0, naive, 1.0), 1.0)
    return se, deff


def _profile_check(problem, values, sigma2, deff, identified, lo, hi, labels):
    """Apply the shininess profiles: widen intervals (lo, hi) to the profile's, and return
    (flat labels, {label: profile}); `identified` is updated in place."""
    flat, out = [], {}
    comp = np.concatenate([[i] * g.size for i, g in enumerate(problem.params.groups)])
    from scipy.special import chdtri  # (chi2.ppf(q, p) is chdtri(p, 1 − q); scipy.stats costs
    # a second of import)

    threshold = float(chdtri(len(values), 1.0 - 0.95))  # simultaneous: every free value at once
    for prof in profiles(problem, values):
        j = np.flatnonzero(comp == prof.group)
        # the subsample's Δcost scaled to all the face's pixels, over σ² and the design effect
        delta = ((prof.cost - prof.cost.min()) * prof.pixels / max(prof.sampled, 1)
                 / max(sigma2, 1e-300) / deff[j[0]])
        ok = delta <= threshold
        label = labels[j[0]]
        out[label] = {"shininess": prof.grid.tolist(), "delta": delta.tolist()}
        if ok[0] and ok[-1]:  # the lowest and the highest shininess explain the images alike
            flat.append(label)
            identified[j] = False
            speculars = [c for c in prof.columns if ".specular" in labels[c]]
            identified[speculars] = False
            continue
        inside = prof.grid[ok]
        low = 0.0 if ok[0] else inside.min()
        high = 128.0 if ok[-1] else inside.max()
        lo[j], hi[j] = np.minimum(lo[j], low), np.maximum(hi[j], high)
        colors = prof.colors[ok]
        lo[prof.columns] = np.minimum(lo[prof.columns], colors.min(axis=0))
        hi[prof.columns] = np.maximum(hi[prof.columns], colors.max(axis=0))
    return flat, out


def diagnose(result, rtol: float = 1e-6, images=None, profile: bool = True) -> "Diagnosis":
    """Identifiability, uncertainty and (given the fitted `images`, (H, W, 3) per fitted
    view) image errors of a calib.solve Solution. profile: check each free shininess along
    its cost profile (calib.solve.start.profiles)."""
    problem = result.problem
    labels = problem.params.labels()
    r, J = result.linearized if result.linearized is not None else \
        linearize(problem, result.values)
    s, identified, combos, dead = identifiability(J, labels, rtol)
    n_obs, p = problem.n_values, len(result.values)
    dof = max(n_obs - p, 1)
    sigma2 = result.cost / dof
    se, deff = _local_stderr(problem, J, r, result.values, identified, sigma2, n_obs, dof)
    lo, hi = result.values - Z95 * se, result.values + Z95 * se
    flat, profs = [], {}
    if profile:
        flat, profs = _profile_check(problem, result.values, sigma2, deff, identified, lo, hi,
                                     labels)
    bounds = np.array(problem.params.bounds())
    lo, hi = np.maximum(lo, bounds[:, 0]), np.minimum(hi, bounds[:, 1])
    stuck = identified & at_bound(result.values, bounds) & ~(se > 1e-12 * np.maximum(
        1.0, np.abs(result.values)))
    identified &= ~stuck
    se[~identified] = np.nan
    lo[~identified], hi[~identified] = np.nan, np.nan
    views = []
    if images is not None:
        for i, img in enumerate(images):
            target = problem.targets[i].display(problem.exposure(i, result.state))
            covered = np.asarray(problem.views[i].geometry.frags.coverage())
            views.append(image_errors(img, target, problem.targets[i].counted, covered))
    return Diagnosis(labels, result.values, se, lo, hi, identified, s, combos, dead,
                     float(sigma2), dof, views, flat, profs,
                     [labels[j] for j in np.flatnonzero(stuck)])


def at_bound(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(n,) bool: values on a finite bound of theirs (bounds (n, 2)), to 1e-6 of the range
    (a GL value is float32)."""
    span = np.where(np.isfinite(bounds).all(axis=1), bounds[:, 1] - bounds[:, 0], 1.0)
    tol = 1e-6 * np.maximum(span, 1.0)
    with np.errstate(invalid="ignore"):
        return (np.abs(values - bounds[:, 0]) <= tol) | (np.abs(values - bounds[:, 1]) <= tol)
