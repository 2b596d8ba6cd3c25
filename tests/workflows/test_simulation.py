"""Local simulated sessions: the slots claimed in id order, the slowest participants started first.

The protocol is the smallest the simulate tests use (two methods, one screwdriver trial each,
6 s timeout): a session takes a few seconds here.
"""

from __future__ import annotations

import pandas as pd
import pytest

from hitl_study.operators.params import draw_participant, participant_seed
from hitl_study.study.export import trials_table
from hitl_study.study.store import Store
from hitl_study.workflows.simulation import participant_ids, simulate_study, slowest_first

from tests.workflows.small_protocol import PROTOCOL_TEXT

SEED = 3


@pytest.fixture
def protocol(tmp_path):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL_TEXT)
    return path


def _skill(pid: str) -> float:
    return draw_participant(participant_seed(SEED, pid)).skill


def test_slowest_first_orders_by_skill_and_is_not_the_id_order():
    ids = participant_ids(6)
    order = slowest_first(ids, SEED)
    skills = [_skill(pid) for pid in order]
    assert sorted(order) == ids and skills == sorted(skills)
    assert order != ids  # with these seeds the order does change: the test can fail
    assert slowest_first(list(reversed(ids)), SEED) == order


def _sessions(data) -> pd.DataFrame:
    with Store.existing(data) as store:
        return pd.read_sql_query("SELECT participant, slot, method_order, seed, ended_at "
                                 "FROM sessions ORDER BY participant", store.db)


def _first_block_starts(data) -> dict[str, str]:
    """Participant -> ``started_at`` of their first block (when their session really ran)."""
    with Store.existing(data) as store:
        rows = store.db.execute(
            "SELECT s.participant, b.started_at FROM blocks b JOIN sessions s "
            "ON b.session_id = s.id WHERE b.position = 1").fetchall()
    return {participant: started for participant, started in rows}


def test_two_workers_give_the_slots_and_trials_of_one(protocol, tmp_path):
    one = simulate_study(protocol, tmp_path / "one", 3, seed=SEED, jobs=1, show_progress=False)
    two = simulate_study(protocol, tmp_path / "two", 3, seed=SEED, jobs=2, show_progress=False)
    assert [s.status for s in two] == ["completed"] * 3 and not any(s.resumed for s in two)
    assert [s.participant for s in two] == [s.participant for s in one]
    sessions_one, sessions_two = _sessions(tmp_path / "one"), _sessions(tmp_path / "two")
    by_id = sessions_two.set_index("participant")
    assert list(by_id.loc[["S01", "S02", "S03"], "slot"]) == [0, 1, 2]
    for column in ("slot", "method_order", "seed"):
        assert sessions_one.set_index("participant")[column].equals(by_id[column])
    drop = ["started_at", "ended_at"]
    with Store.existing(tmp_path / "one") as a, Store.existing(tmp_path / "two") as b:
        assert trials_table(a).drop(columns=drop).equals(trials_table(b).drop(columns=drop))
    # the third to start began after one of the first two had finished
    order = slowest_first(participant_ids(3), SEED)
    started = _first_block_starts(tmp_path / "two")
    ended = by_id["ended_at"]
    assert started[order[2]] >= min(ended[order[0]], ended[order[1]])
