"""Pictures of a fit: target, fit and residual side by side; the cost per evaluation."""

from __future__ import annotations

import io

import numpy as np

from model.render import to_uint8

from ..tables.io import atomic_write


def _save(fig, path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    atomic_write(path, buf.getvalue())


def residual_image(fit, path, view: int = 0) -> None:
    """Target | fit | signed residual (fit − target, mean over channels, in 1/255) of fitted
    view `view` of a calib.fit.Fit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = fit.problem
    drawn = to_uint8(fit.images[view]) / 255.0
    target = problem.targets[view].display(problem.exposure(view, fit.state))
    res = (drawn - target).mean(axis=-1) * 255
    res[~problem.targets[view].counted] = np.nan
    lim = max(float(np.nanpercentile(np.abs(res), 99)), 1.0)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, img, title in ((axes[0], target, "target"), (axes[1], drawn, "fit")):
        ax.imshow(img)
        ax.set_title(title)
    im = axes[2].imshow(res, cmap="RdBu_r", vmin=-lim, vmax=lim)
    axes[2].set_title("fit − target (1/255)")
    fig.colorbar(im, ax=axes[2], fraction=0.046)
    for ax in axes:
        ax.axis("off")
    _save(fig, path)
    plt.close(fig)


def convergence_plot(result, path) -> None:
    """The cost Σ r² at every residual evaluation of a solve (a calib.solve Solution, with a
    history: solved with progress), log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.4))
    h = np.asarray(result.history, float)
    ax.semilogy(np.arange(1, len(h) + 1), np.maximum(h, 1e-300))
    ax.set_xlabel("residual evaluation")
    ax.set_ylabel("Σ r² (reduced)")
    ax.set_title(f"{result.solver}: {result.status}, {result.steps} steps")
    ax.grid(alpha=0.3)
    _save(fig, path)
    plt.close(fig)
