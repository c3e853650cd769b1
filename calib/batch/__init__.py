"""Many fits of one scene in one program: `fit_many(scene, targets=..., starts=...)`.

- `members`: the members' targets, masks and starts checked, each made a Problem on the
  scene's views as rasterized once;
- `budget`: what a batch needs in memory, before anything is allocated;
- `mapped`: one compiled program over members (their differing inputs stacked, `lockstep`
  of them at a time through `jax.vmap`);
- `solve`: the members' solves through it, each member's Solution its own;
- `many`: `fit_many`, the whole fit of every member.
"""

from .._lazy import lazy

__all__ = ["Mapped", "fit_many", "solve_many"]
lazy(__name__, {"Mapped": ".mapped", "fit_many": ".many", "solve_many": ".solve"})
