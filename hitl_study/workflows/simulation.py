"""Whole sessions with simulated participants, in parallel processes, into a study's store.

Each local worker process opens its own :class:`~hitl_study.study.store.Store` on the same data
directory (SQLite WAL lets them write side by side); sessions are flagged synthetic and live in the
same store as real ones. Completed participants are skipped and interrupted ones resumed, so
running the same command again after a crash finishes the study without redoing a finished trial.
On Ray the sessions run away from the store and the driver commits each whole
(:mod:`hitl_study.workflows.ray_sessions`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hitl_study.types import SessionStatus

LOCK_RETRIES = 5  # reruns of a session whose store stayed locked past the busy timeout


@dataclass(frozen=True)
class SimulatedSession:
    """What one simulated participant's run did.

    Attributes
    ----------
    participant : str
    status : str
        ``completed``, ``skipped`` (completed before) or ``interrupted``.
    resumed : bool
    trials_run : int
    seconds : float
        Wall-clock time of the run.
    """

    participant: str
    status: str
    resumed: bool
    trials_run: int
    seconds: float


def participant_ids(n: int) -> list[str]:
    """``S01`` .. ``Snn`` (three digits from 100 participants on)."""
    width = max(2, len(str(n)))
    return [f"S{k:0{width}d}" for k in range(1, n + 1)]


def simulate_participant(protocol_path: str | Path, data_dir: str | Path, participant: str,
                         seed: int = 0, queue: Any = None, claimed: bool = False) -> SimulatedSession:
    """Run (or resume, or skip) one simulated participant's session in the study's store.

    Parameters
    ----------
    protocol_path, data_dir : str or Path
    participant : str
        Pseudonymous id (``S01``).
    seed : int
        Seeds the participant's draw together with the id (the same draw for every method).
    queue : queue-like, optional
        Receives each :class:`~hitl_study.study.apparatus.SessionStep` as it happens (trials
        finished ...): structured messages, not text.
    claimed : bool
        The driver registered this session just before (:func:`claim_new_sessions`): it is run
        from its start, not reported as resumed.

    Returns
    -------
    SimulatedSession
    """
    from hitl_study.study.protocol import load_protocol
    from hitl_study.study.store import Store, retry_while_locked

    started = time.monotonic()
    loaded = load_protocol(protocol_path)
    say = queue.put if queue is not None else None

    def attempt() -> SimulatedSession:
        with Store(data_dir) as store:
            existing = store.session_for(participant)
            if existing is not None and existing.status == SessionStatus.COMPLETED:
                return SimulatedSession(participant, "skipped", False, 0,
                                        time.monotonic() - started)
            run = run_simulated_session(loaded, store, participant, seed,
                                        resume=existing is not None, progress=say)
        return replace(run, resumed=run.resumed and not claimed,
                       seconds=time.monotonic() - started)

    # a worker that lost the write lock to the others for the whole busy timeout reopens the
    # store and resumes its session, waiting a little longer each time
    return retry_while_locked(attempt, tries=LOCK_RETRIES + 1, pause_s=lambda failures: 0.5 * failures)


def run_simulated_session(loaded: Any, store: Any, participant: str, seed: int, *, resume: bool,
                          progress: Callable[[Any], None] | None = None) -> SimulatedSession:
    """One simulated participant's session through the runner, into ``store``.

    The one place a simulated participant, its apparatus and its respondent are made for a
    session, whichever store it runs into (the study's, or a Ray worker's scratch store).

    Parameters
    ----------
    loaded : LoadedProtocol
    store : Store
    participant : str
    seed : int
        Seeds the participant's draw together with the id (the same draw for every method).
    resume : bool
        Continue the participant's session in ``store`` (it must have one).
    progress : callable, optional
        Receives each :class:`~hitl_study.study.apparatus.SessionStep`.

    Returns
    -------
    SimulatedSession
    """
    import torch

    torch.set_num_threads(1)
    from hitl_study.operators.params import draw_participant, participant_seed
    from hitl_study.operators.participant import SimulatedParticipant
    from hitl_study.operators.respondent import SimulatedRespondent
    from hitl_study.study.runner import run_session
    from hitl_study.workflows.sim_apparatus import SimApparatus

    started = time.monotonic()
    pseed = participant_seed(seed, participant)
    params = draw_participant(pseed)
    control_hz = loaded.protocol.control_hz
    source = SimulatedParticipant(params, seed=pseed, control_hz=control_hz)
    apparatus = SimApparatus(source, control_hz=control_hz)
    try:
        summary = run_session(loaded, store, participant, apparatus,
                              SimulatedRespondent(params, seed=pseed), resume=resume,
                              synthetic=True, progress=progress)
    finally:
        apparatus.close()
    return SimulatedSession(participant, summary.status, summary.resumed, summary.trials_run,
                            time.monotonic() - started)


def _total_trials(protocol_path: str | Path) -> int:
    from hitl_study.study.protocol import load_protocol

    p = load_protocol(protocol_path).protocol
    return len(p.methods) * len(p.tasks) * p.trials_per_block


class _Throughput:
    """Simulated seconds finished across all workers, against the wall clock since the start."""

    def __init__(self) -> None:
        self.started = time.monotonic()
        self.sim_s = 0.0

    def add(self, step: Any) -> None:
        self.sim_s += step.sim_s

    def label(self) -> str:
        wall = time.monotonic() - self.started
        return f"{self.sim_s / wall:.1f}x real time" if self.sim_s > 0 and wall > 0 else ""


def simulate_study(protocol_path: str | Path, data_dir: str | Path, participants: int,
                   seed: int = 0, jobs: int = 1, show_progress: bool = True,
                   backend: str = "local", address: str | None = None) -> list[SimulatedSession]:
    """Simulate ``participants`` sessions (``S01`` ..), ``jobs`` at a time, with a progress bar.

    Parameters
    ----------
    protocol_path, data_dir : str or Path
    participants : int
    seed : int
        Seed of the participants' draws.
    jobs : int
        Worker processes, or the CPUs of the Ray instance started here (1, local: this process).
    show_progress : bool
        Show one rich progress bar of finished trials across all workers, with its ETA and the
        real-time factor (simulated seconds finished per wall-clock second, all workers together).
    backend : {"local", "ray"}
        Where the sessions run. ``local``: this process or local worker processes, each session
        writing to the study's store itself, trial by trial. ``ray``: one Ray task each, on a Ray
        instance started here or on the cluster at ``address``; the driver claims every
        session's counterbalancing slot in the store first, each task runs into a scratch store
        of its own and returns the session's records, and the driver commits each session whole
        (:mod:`hitl_study.workflows.ray_sessions`, docs/scale_out.md).
    address : str, optional
        A running Ray cluster (``ray start --head`` prints it; only with ``backend="ray"``).

    Returns
    -------
    list of SimulatedSession
        In participant order.
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from hitl_study.study.apparatus import StepKind
    from hitl_study.study.store import Store
    from hitl_study.workflows.backends import check_backend

    check_backend(backend, address)
    ids = participant_ids(participants)
    total = _total_trials(protocol_path) * len(ids)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
               TextColumn("{task.fields[speed]}"))
    throughput = _Throughput()
    with Progress(*columns, disable=not show_progress, transient=False) as progress:
        bar = progress.add_task("simulated trials", total=total, speed="")

        def show(step: Any) -> None:
            throughput.add(step)
            progress.update(bar, advance=int(step.kind == StepKind.TRIAL), speed=throughput.label())

        Store(data_dir).close()  # create it here, once, before workers open it side by side
        results = _run_sessions(backend, protocol_path, data_dir, ids, seed, jobs, address, show)
        progress.update(bar, completed=total)
    return [results[pid] for pid in ids]


def _run_sessions(backend: str, protocol_path: str | Path, data_dir: str | Path, ids: list[str],
                  seed: int, jobs: int, address: str | None,
                  show: Callable[[Any], None]) -> dict[str, SimulatedSession]:
    """The sessions on ``backend``: Ray tasks committed by this driver, or local processes
    writing to the store themselves."""
    if backend == "ray":
        from hitl_study.workflows.ray_sessions import simulate_on_ray

        return simulate_on_ray(protocol_path, data_dir, ids, seed, jobs, address, show)
    run = _RUNNERS["here" if jobs <= 1 else "pool"]
    return run(str(protocol_path), str(data_dir), ids, seed, jobs, show)


def drain_steps(queue: Any, show: Callable[[Any], None]) -> None:
    """Show every step waiting in ``queue``."""
    while not queue.empty():
        show(queue.get())


def _simulate_here(protocol_path: str, data_dir: str, ids: list[str], seed: int, jobs: int,
                   show: Callable[[Any], None]) -> dict[str, SimulatedSession]:
    """The sessions one after the other in this process."""
    import queue as queues

    steps: queues.SimpleQueue = queues.SimpleQueue()
    results = {}
    for pid in ids:
        results[pid] = simulate_participant(protocol_path, data_dir, pid, seed, steps)
        drain_steps(steps, show)
    return results


def claim_new_sessions(protocol_path: str | Path, data_dir: str | Path, ids: list[str]) -> set[str]:
    """Register every participant of ``ids`` that has no session yet, in ``ids`` order.

    Each takes the next free counterbalancing slot now, so the slots follow the ids whichever
    worker starts first; sessions begun before keep theirs. A session's ``started_at`` is then
    the moment its slot was claimed (as on Ray); its first block's is when it ran.

    Returns
    -------
    set of str
        The ids registered here.
    """
    from hitl_study.study.protocol import load_protocol
    from hitl_study.study.runner import register
    from hitl_study.study.store import Store
    from hitl_study.workflows.checkpoints import PolicyCheckpoints

    loaded = load_protocol(protocol_path)
    claimed = set()
    with Store(data_dir) as store:  # the participants' claims end with it, before workers start
        for pid in ids:
            if store.session_for(pid) is None:
                register(store, loaded, pid, resume=False, synthetic=True,
                         checkpoints=PolicyCheckpoints())
                claimed.add(pid)
    return claimed


def slowest_first(ids: list[str], seed: int) -> list[str]:
    """``ids`` by the participant's skill, lowest first (ties by id).

    A session's length follows its participant's skill (r = -0.89 between skill and the sum of a
    participant's nine trial times with Cartesian, Point-and-Go and HITL-D in docs/calibration),
    so starting the longest first leaves the workers the shortest to share at the end.
    """
    from hitl_study.operators.params import draw_participant, participant_seed

    skill = {pid: draw_participant(participant_seed(seed, pid)).skill for pid in ids}
    return sorted(ids, key=lambda pid: (skill[pid], pid))


def _simulate_in_pool(protocol_path: str, data_dir: str, ids: list[str], seed: int, jobs: int,
                      show: Callable[[Any], None]) -> dict[str, SimulatedSession]:
    """The sessions in ``jobs`` worker processes, their steps shown as they come.

    The slots are claimed first, in id order; then the sessions start slowest first
    (:func:`slowest_first`). Either way each participant gets the same slot and the same trials
    as with one process.
    """
    from multiprocessing import Manager

    from hitl_study.workflows.failures import UnitFailures, future_results

    claimed = claim_new_sessions(protocol_path, data_dir, ids)
    results, failures = {}, UnitFailures("sessions")
    with Manager() as manager, ProcessPoolExecutor(max_workers=jobs) as pool:
        steps = manager.Queue()
        futures = {pool.submit(simulate_participant, protocol_path, data_dir, pid, seed,
                               steps, pid in claimed): pid for pid in slowest_first(ids, seed)}
        for future, session in future_results(futures, failures, lambda: drain_steps(steps, show)):
            results[futures[future]] = session
        drain_steps(steps, show)
    failures.raise_if_any(len(ids), "kept")
    return results


_RUNNERS = {"here": _simulate_here, "pool": _simulate_in_pool}
