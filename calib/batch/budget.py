"""What a batch of fits needs in memory, estimated from the scene and the member count before
anything is read or allocated, and how many members it runs at once.

Every member's results stay in memory until the batch returns them: per fitted view its
target (float64 RGB), counted mask, outlier mask and fitted image (float64 RGB), and per
held-out view its fitted image, KEPT_FITTED and KEPT_HELD bytes a pixel (plus KEPT_FULL for
the per-pixel residual's data, where the reduction is not exact). The members in flight at
once (the solve's `lockstep` group) each need what a single fit of the scene needs
(model.budget.need, its measured bytes a pixel and a triangle): an upper bound, since the
rasterized views, which are part of that figure, are held once, by the batch, and counted
once more.

    lockstep = lockstep_within(scene, members, lockstep, fitted, held, full)
    # BudgetError with the estimate and the limit where not even one member fits
"""

from __future__ import annotations

from model.budget import BudgetError, limit, need

KEPT_FITTED = 3 * 8 + 1 + 1 + 3 * 8    # target, counted, outliers, fitted image
KEPT_HELD = 3 * 8                     # fitted image
KEPT_FULL = 64                        # a counted fragment's per-pixel rows' data


def kept(scene, fitted: int, held: int, full: bool) -> int:
    """Bytes one member's results hold."""
    per = fitted * (KEPT_FITTED + (KEPT_FULL if full else 0)) + held * KEPT_HELD
    return scene.width * scene.height * per


def lockstep_within(scene, members: int, lockstep: int, fitted: int, held: int,
                    full: bool) -> int:
    """`lockstep`, or fewer members in flight where that many would not fit beside the
    members' results and the shared views; BudgetError where not even one would."""
    each = fitted * need(scene.width, scene.height, len(scene.mesh.triangles), "fit")
    results = members * kept(scene, fitted, held, full)
    available = limit()
    room = available - results - each          # (the views, rasterized once)
    if room < each:
        gb = lambda b: f"{b / (1 << 30):.1f} GB"
        raise BudgetError(
            f"{scene.path or 'scene'}: a batch of {members} fits of {fitted} view(s) of "
            f"{scene.width}x{scene.height} pixels needs about {gb(results + 2 * each)} "
            f"({gb(results)} for the members' results, {kept(scene, fitted, held, full):,} "
            f"bytes each, and {gb(2 * each)} to fit one at a time); {gb(available)} is "
            "available (set CALIB_MEMORY_LIMIT to change the limit); fit fewer members per "
            "batch")
    return max(1, min(lockstep, room // each))
