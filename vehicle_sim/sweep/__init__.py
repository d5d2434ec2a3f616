"""Parameter studies: sweeps, designs of experiments and Monte Carlo over vehicle_sim cars.

    study = sweep.load_study('study.yaml')          # study.py: the file, checked (StudyError)
    table = sweep.run_study(study, 'results/')      # execute.py: batches, local or Dask, resumable

sampling.py turns the study's `vary:` / `cars:` / `derived:` into the car table, procedures.py runs
one batch of (car, speed) rows of one test, output.py writes results.parquet, plots and index.html,
cli.py is `vehicle_sim_sweep`.  docs/sweep.md has the study file format.  No ROS in here.
"""
from __future__ import annotations

from .spec import Study, StudyError  # noqa: F401
from .study import load_study, parse_study  # noqa: F401
from .execute import run_study  # noqa: F401
