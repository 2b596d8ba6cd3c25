"""Units that raise on their workers: the others finish and are kept, then one error names them."""

from __future__ import annotations

from pathlib import Path

import pytest

from hitl_study.cli import main
from hitl_study.errors import UserInputError, WorkerError
from hitl_study.workflows.backends import run_units
from hitl_study.workflows.failures import UnitFailures, unit_label

UNITS = [{"unit": i} for i in range(4)]


def fails_on_two(unit: int) -> dict:
    """A unit function that raises a bug on unit 2 (module-level: workers pickle it)."""
    return {"unit": unit, "inverse": 1.0 / (unit - 2)}


def refuses_two(unit: int) -> dict:
    """A unit function that finds bad input on unit 2."""
    if unit == 2:
        raise UserInputError("unit two is refused", path="spec.yaml", line=7, key="unit")
    return {"unit": unit}


def _logged(message: str) -> str:
    return Path(message.split("tracebacks in ")[1]).read_text()


def _run(function, backend: str, jobs: int) -> tuple[dict, BaseException]:
    kept = {}
    with pytest.raises((WorkerError, UserInputError)) as raised:
        run_units(function, UNITS, backend=backend, jobs=jobs, show_progress=False,
                  on_result=lambda index, row: kept.setdefault(index, row))
    return kept, raised.value


def _check_bug(kept: dict, error: BaseException) -> None:
    assert isinstance(error, WorkerError)
    assert sorted(kept) == [0, 1, 3]  # every other unit finished and was handed over
    assert kept[3] == {"unit": 3, "inverse": 1.0}
    message = str(error)
    assert message.startswith("1 of 4 units failed on its worker (first: unit=2: "
                              "ZeroDivisionError: float division by zero); the 3 others finished "
                              "and were kept; run the same command again to rerun it; "
                              "tracebacks in ")
    assert "in fails_on_two" in _logged(message)  # the worker's own traceback


def _check_bad_input(kept: dict, error: BaseException) -> None:
    assert isinstance(error, UserInputError)
    assert sorted(kept) == [0, 1, 3]
    assert error.one_line() == (
        "spec.yaml:7: unit: unit two is refused (unit=2; 1 of 4 units failed on its worker; the 3 "
        "others finished and were kept; run the same command again to rerun it)")


def test_local_processes_keep_the_others_and_name_the_failed_unit():
    _check_bug(*_run(fails_on_two, "local", 2))
    _check_bad_input(*_run(refuses_two, "local", 2))


def test_ray_tasks_keep_the_others_and_name_the_failed_unit():
    pytest.importorskip("ray")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:  # one instance for both: run_units joins it
        _check_bug(*_run(fails_on_two, "ray", 2))
        _check_bad_input(*_run(refuses_two, "ray", 2))
    finally:
        ray.shutdown()


def test_no_failure_raises_nothing_and_several_are_counted():
    failures = UnitFailures("sessions")
    failures.raise_if_any(3, "committed")
    failures.add("S01", KeyError("a"))
    failures.add("S03", KeyError("b"))
    with pytest.raises(WorkerError, match=r"^2 of 3 sessions failed on their workers \(first: "
                       r"S01: KeyError: 'a'\); the 1 other finished and was committed; run the same command "
                       r"again to rerun them; tracebacks in /"):
        failures.raise_if_any(3, "committed")


def test_a_unit_is_named_by_its_scalar_arguments():
    assert unit_label({"task": "pour", "seed": 3, "shipped": {"a": 1}}) == "task=pour, seed=3"
    assert unit_label({"shipped": {}}) == "a unit"


def test_the_cli_prints_a_worker_error_in_one_line_with_status_1(monkeypatch, capsys):
    # the trials' failures themselves are run above; here only the command line's handling
    def failing_validation(*args, **kwargs):
        failures = UnitFailures("units")
        failures.add("task=screwdriver, method=cartesian, seed=1", ValueError("boom"))
        failures.raise_if_any(2)

    monkeypatch.setattr("hitl_study.workflows.validate.validate_participants", failing_validation)
    status = main(["validate-participants", "--seeds", "2", "--methods", "cartesian",
                   "--tasks", "screwdriver", "--jobs", "2"])
    err = capsys.readouterr().err
    assert status == 1
    assert err.count("\n") == 1
    assert err.startswith("error: 1 of 2 units failed on its worker (first: task=screwdriver, "
                          "method=cartesian, seed=1: ValueError: boom); the 1 other finished; ")
    assert Path(err.split("tracebacks in ")[1].strip()).read_text().startswith(
        "task=screwdriver, method=cartesian, seed=1\n")
