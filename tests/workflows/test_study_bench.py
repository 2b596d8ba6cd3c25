"""``bench``'s study section: a whole simulated study timed, beside readings of the machine."""

from __future__ import annotations

import tempfile

import pytest

from hitl_study.commands.bench import BENCH_MODULES, selected_sections
from hitl_study.errors import UserInputError
from hitl_study.study.export import trials_table
from hitl_study.study.store import Store
from hitl_study.workflows.simulation import simulate_study
from hitl_study.workflows.study_bench import (SCRATCH_PREFIX, arm_physics_us, python_loop_s,
                                              run_benchmarks, study_speed)

from tests.workflows.small_protocol import PROTOCOL_TEXT


@pytest.fixture
def protocol(tmp_path):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL_TEXT)
    return path


def test_the_study_is_timed_and_its_trials_are_those_of_a_plain_run(protocol, tmp_path, monkeypatch):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    speed = study_speed(protocol, participants=2, jobs=1, seed=4)
    # the scratch store is removed (the URDF the scene writes to the temporary folder stays)
    assert not list(scratch.glob(f"{SCRATCH_PREFIX}*"))
    assert speed["sessions_completed"] == 2 and speed["trials"] == 4  # 2 methods x 1 trial each
    low, middle, high = speed["session_wall_s"]
    assert 0 < low <= middle <= high <= speed["wall_s"]
    assert 0 < speed["cpu_s"] and 0 < speed["cpu_share"] <= 2.5

    simulate_study(protocol, tmp_path / "plain", 2, seed=4, jobs=1, show_progress=False)
    with Store.existing(tmp_path / "plain") as store:
        plain = trials_table(store)
    # the same seeds give the same trials: the bench times the run a researcher would make
    assert speed["simulated_trial_s"] == pytest.approx(plain["completion_time_s"].sum(), abs=0.05)
    assert 0 < speed["simulated_trial_s"] <= 4 * 6.0  # four trials of at most 6 s
    assert speed["solved_share"] == pytest.approx(plain["success"].mean(), abs=1e-3)


def test_a_protocol_that_cannot_run_is_left_out_saying_why(tmp_path):
    bad = tmp_path / "protocol.yaml"
    bad.write_text(PROTOCOL_TEXT.replace(
        "{controller: point_and_go}", "{controller: hitl_d, params: {checkpoint: missing.pt}}"))
    out = run_benchmarks(quick=True, protocol=bad)
    assert "missing.pt" in out["study"]["skipped"]
    assert "goal_met" not in out
    assert set(out["machine"]) == {"before"}  # nothing ran that "after" would compare with


def test_the_quick_study_lies_between_two_sets_of_machine_readings(protocol):
    out = run_benchmarks(quick=True, protocol=protocol)
    assert out["study"]["sessions_completed"] == 1 and "goal_met" not in out
    for when in ("before", "after"):
        readings = out["machine"][when]
        assert readings["python_loop_10m_additions_s"] > 0
        assert 0 < readings["arm_physics_us_per_substep"] < 10_000
        assert readings["cartesian_10s_real_time_factor"] > 0


def test_machine_readings_grow_with_the_work():
    assert 0 < python_loop_s(additions=200_000, repeats=1) < python_loop_s(additions=2_000_000,
                                                                           repeats=1)
    assert arm_physics_us(seconds=0.25) > 0


def test_the_study_runs_only_when_named():
    default = selected_sections([])
    assert "study" not in default and default == [s for s in BENCH_MODULES if s != "study"]
    assert selected_sections(["study"]) == ["study"]
    assert selected_sections(["study,sim", "trials"]) == ["sim", "trials", "study"]  # module order
    with pytest.raises(UserInputError, match="'studies'"):
        selected_sections(["studies"])
