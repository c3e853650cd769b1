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
  interval is v̂ ± 1.96·se. These are local (linearized) statements; a second, distant
  minimum (e.g. a highlight no vertex sees) is not detected by them: `identified` only says
  the data fix the value locally.
- saturation: clamped colors carry no gradient; the fraction of counted pixel channels at 0 or
  1 is reported for the target and for the fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from model.render import image, to_uint8

from .aot import compiled
from .color import delta_e_2000_srgb
from .fit import jacobian
from .residual import view_lighting

Z95 = 1.959963984540054


@dataclass
class Diagnosis:
    """Per value (n,): stderr, ci_low, ci_high (NaN where not identified), identified;
    singular_values of the column-scaled J; unidentified: [{"strength", "combination"}];
    no_effect: labels of values that change no counted pixel; views: per-view image errors."""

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


def _image(_, view, state) -> jax.Array:
    """(H, W, 3) float64 image of the fitted state in one view."""
    return image(view.geometry, view_lighting(view, state), view.key, jnp.float64)


def fitted_image(problem, state, i: int) -> np.ndarray:
    """(H, W, 3) float64 image of `state` in view i of `problem` (unrounded)."""
    view = problem.views[i]
    return np.asarray(compiled(_image, None, view, state)(view, state))


def _delta_e(_, pred, target) -> jax.Array:
    return delta_e_2000_srgb(pred, target)


def _image_errors(problem, result, i: int) -> dict:
    from skimage.metrics import structural_similarity

    view = problem.views[i]
    state = result.state
    pred8 = to_uint8(fitted_image(problem, state, i)) / 255.0
    target, counted = problem.targets[i], problem.counted[i]
    diff = (pred8 - target)[counted] * 255
    pair = (pred8[counted], target[counted])
    de = np.asarray(compiled(_delta_e, None, *pair)(*pair))
    _, ssim_map = structural_similarity(pred8, target, channel_axis=2, data_range=1.0, full=True)
    on = counted & np.asarray(view.geometry.frags.coverage())  # the scene, not the background
    sat = lambda img: float(np.mean((img[on] >= 254.5 / 255) | (img[on] <= 0.5 / 255)))
    return {"rmse_255": float(np.sqrt(np.mean(diff ** 2))), "delta_e_mean": float(de.mean()),
            "delta_e_p95": float(np.percentile(de, 95)),
            "ssim": float(ssim_map.mean(axis=-1)[counted].mean()),
            "saturated_target": sat(target), "saturated_fit": sat(pred8),
            "pixels": int(counted.sum())}


def row_clusters(problem) -> np.ndarray:
    """(rows,) the triangle (cluster) of every residual row, numbered across views; prior
    rows are clusters of their own."""
    out, offset = [], 0
    for view in problem.views:
        if problem.reduce:
            k, rows = np.asarray(view.A).shape[:2]
            ids = np.repeat(np.arange(k), rows * 3)
        else:
            tri = np.asarray(view.geometry.frags.tri)[np.asarray(view.sel)]
            _, ids = np.unique(tri, return_inverse=True)
            ids = np.repeat(ids, 3)
        out.append(ids + offset)
        offset += int(ids.max()) + 1 if len(ids) else 0
    if problem.prior is not None:
        out.append(offset + np.arange(len(problem.prior[0])))
    return np.concatenate(out)


def diagnose(result, rtol: float = 1e-6, images: bool = True) -> Diagnosis:
    """Identifiability, uncertainty and (with `images`) image errors of a FitResult."""
    problem = result.problem
    labels = problem.params.labels()
    J = jacobian(problem, result.values)
    s, identified, combos, dead = identifiability(J, labels, rtol)
    n_obs, p = problem.n_values, len(result.values)
    dof = max(n_obs - p, 1)
    sigma2 = result.cost / dof
    se = np.full(p, np.nan)
    keep = np.flatnonzero(identified)
    if len(keep):
        norms = np.linalg.norm(J[:, keep], axis=0)
        Jk = J[:, keep] / norms                       # scaled: weak directions stay in
        bread = np.linalg.pinv(Jk.T @ Jk, rcond=1e-12) / np.outer(norms, norms)
        Jk = J[:, keep]
        r = np.asarray(problem.residual(result.values))
        clusters = row_clusters(problem)
        scores = np.zeros((clusters.max() + 1, len(keep)))
        np.add.at(scores, clusters, Jk * r[:, None])
        g = len(np.unique(clusters))
        meat = scores.T @ scores * (g / max(g - 1, 1)) * ((n_obs - 1) / dof)
        robust = np.diag(bread @ meat @ bread)
        se[keep] = np.sqrt(np.clip(np.maximum(sigma2 * np.diag(bread), robust), 0, None))
    se[~identified] = np.nan
    return Diagnosis(labels, result.values, se, result.values - Z95 * se,
                     result.values + Z95 * se, identified, s, combos, dead, float(sigma2), dof,
                     [_image_errors(problem, result, i) for i in range(len(problem.views))]
                     if images else [])


def summary(views: list) -> dict:
    """Image errors over all views, weighted by counted pixels."""
    w = np.array([v["pixels"] for v in views], float)
    w /= w.sum()
    keys = ("rmse_255", "delta_e_mean", "delta_e_p95", "ssim", "saturated_target", "saturated_fit")
    out = {k: float(np.sum(w * [v[k] for v in views])) for k in keys}
    out["rmse_255"] = float(np.sqrt(np.sum(w * [v["rmse_255"] ** 2 for v in views])))
    return out
