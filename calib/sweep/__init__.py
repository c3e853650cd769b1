"""Many fits: a sweep over scene files, resumable, into one results table, on an engine.

    calib fit A.toml B.toml ... -o OUTDIR/ [--jobs N] [--scheduler ADDRESS]

calib.sweep.plan (the jobs: names in OUTDIR, content keys), calib.sweep.folder (OUTDIR: the
sweep's manifest, per-fit records, results.csv), calib.sweep.task (one fit, where an engine runs
it), calib.sweep.engine (in this process, or Dask workers), calib.sweep.sweep (the command).
Nothing here imports JAX or Dask until a sweep runs.
"""

from .plan import Job, SweepError, names, plan

__all__ = ["Job", "SweepError", "names", "plan"]
