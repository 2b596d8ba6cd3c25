"""The backends of simulated work: the same units give the same rows, in order, on each."""

from __future__ import annotations

import pytest

from hitl_study.errors import UserInputError
from hitl_study.workflows.backends import check_backend, run_units
from hitl_study.workflows.validate import run_simulated_trial

UNITS = [{"task": "screwdriver", "method": "cartesian", "seed": s, "timeout_s": 8.0,
          "familiarization_s": 0.0} for s in (3, 0)]


def _rows(backend: str, jobs: int) -> list[dict]:
    return run_units(run_simulated_trial, UNITS, backend=backend, jobs=jobs, show_progress=False)


def test_local_processes_and_ray_give_the_same_rows_in_order():
    here = _rows("local", 1)
    assert [r["seed"] for r in here] == [3, 0]
    assert all(r["time_s"] > 0 for r in here)
    assert _rows("local", 2) == here
    pytest.importorskip("ray")
    assert _rows("ray", 2) == here  # a Ray instance started here with 2 CPUs


def test_a_bad_backend_is_refused_before_anything_runs():
    with pytest.raises(UserInputError, match="--backend 'dask': expected local or ray"):
        check_backend("dask", None)
    with pytest.raises(UserInputError, match="add --backend ray"):
        check_backend("local", "10.0.0.1:6379")


@pytest.mark.parametrize("jobs", [1, 2])
def test_each_result_is_handed_over_as_it_finishes(jobs):
    # a resumable caller commits each unit's result before the run ends (docs/experiments.md)
    units = [{"unit": i} for i in range(4)]
    seen = {}
    rows = run_units(dict, units, jobs=jobs, show_progress=False,
                     on_result=lambda index, row: seen.setdefault(index, row))
    assert rows == units
    assert seen == dict(enumerate(units))
