"""Sweeps of HRC runs (``hrc sweep``): worlds × rules × seeds into run directories and one table.

* :class:`SweepSpec`, :func:`run_sweep` (resumable; this process, a process pool or Ray);
* :func:`read_sweep` (the table as a DataFrame: what the app's Compare page loads);
* :func:`choice_statistics` (non-zero-ECE and single-candidate fractions of a run's choices).
"""

from hrc.sweep.runner import SweepSpec, plan_runs, run_sweep, world_slug
from hrc.sweep.table import COLUMNS, NEVER, choice_statistics, read_sweep

__all__ = ["SweepSpec", "run_sweep", "plan_runs", "world_slug", "read_sweep", "choice_statistics",
           "COLUMNS", "NEVER"]
