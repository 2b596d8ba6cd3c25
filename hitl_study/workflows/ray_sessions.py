"""Simulated sessions as Ray tasks that never touch the study's store (docs/scale_out.md).

The driver owns the store. Before anything is dispatched it claims each participant's session
in it (the counterbalancing slot chosen and the running session inserted in one write
transaction, :func:`hitl_study.study.runner.register`), so two drivers, or a rerun, never give
one order slot twice. Each task gets that claim, the protocol file's bytes (and the YAML forms
it names from its folder) and the checkpoints its methods load, as bytes in Ray's object store
keyed by SHA-256; it runs the session into a scratch store in a temporary directory of its own
worker and returns the session's complete records. The driver commits each session whole, in one
write transaction (:meth:`hitl_study.study.store.Store.commit_session_records`).

So a worker needs only the package (the same version as the driver) and no shared filesystem,
and the study's SQLite file is only ever written on the driver's machine (SQLite's locking is
not reliable over network filesystems). A session is committed whole or not at all: a driver
killed mid-run leaves the sessions it had not committed claimed and empty, and the same command
run again runs them from the start, in the slots they claimed, with the same seeds.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hitl_study.errors import UserInputError
from hitl_study.types import SessionStatus
from hitl_study.workflows.backends import ray_instance
from hitl_study.workflows.failures import UnitFailures, ray_results
from hitl_study.workflows.simulation import SimulatedSession, drain_steps, run_simulated_session

#: Where a worker keeps the checkpoints it was shipped, as ``<sha256><suffix>``: shipped once per
#: machine, whatever the number of tasks and workers there.
CHECKPOINT_CACHE = Path(tempfile.gettempdir()) / "hitl_study-checkpoints"


def simulate_on_ray(protocol_path: str | Path, data_dir: str | Path, ids: list[str], seed: int,
                    jobs: int, address: str | None,
                    show: Callable[[Any], None]) -> dict[str, SimulatedSession]:
    """Run each unfinished participant's session as a Ray task; commit each as it returns.

    Parameters
    ----------
    protocol_path, data_dir : str or Path
    ids : list of str
        Participant ids, in the order their slots are claimed.
    seed : int
        Seed of the participants' draws.
    jobs : int
        CPUs of the Ray instance started here (ignored with ``address``).
    address : str, optional
        A running Ray cluster; None starts an instance here.
    show : callable
        Receives each :class:`~hitl_study.study.apparatus.SessionStep` the tasks report.

    Returns
    -------
    dict
        Participant id -> :class:`~hitl_study.workflows.simulation.SimulatedSession`
        (``skipped`` for one completed before).
    """
    import ray
    from ray.util.queue import Queue

    from hitl_study.study.protocol import load_protocol
    from hitl_study.study.store import Store
    from hitl_study.workflows.checkpoints import protocol_checkpoints

    loaded = load_protocol(protocol_path)
    # connected before anything is claimed: a cluster that does not answer leaves no claims
    with ray_instance(jobs, address), Store(data_dir) as store:  # its claims last until the end
        claims, results = claim_sessions(store, loaded, ids)
        steps = Queue()
        files = protocol_files(loaded)
        shipped = ship_checkpoints(protocol_checkpoints(loaded.protocol))
        remote = ray.remote(num_cpus=1)(run_claimed_session)
        refs = {remote.remote(files, loaded.path.name, shipped, records, seed, steps): pid
                for pid, records in claims.items()}
        failures = UnitFailures("sessions")
        for ref, returned in ray_results(refs, failures, lambda: drain_steps(steps, show)):
            results[refs[ref]] = _commit(store, *returned)
        drain_steps(steps, show)
    # a failed session stays claimed and empty, so the same command runs it again
    failures.raise_if_any(len(refs), "committed")
    return results


def claim_sessions(store: Any, loaded: Any, ids: list[str]
                   ) -> tuple[dict[str, dict], dict[str, SimulatedSession]]:
    """Claim the session of each participant not completed yet, in ``ids`` order.

    A participant without a session gets the next free slot; one with an unfinished session
    (claimed by a driver that never committed it) keeps its slot and runs from the start.

    Returns
    -------
    claims : dict
        Participant id -> :meth:`~hitl_study.study.store.Store.records_of` of the claim.
    skipped : dict
        Participant id -> ``skipped`` :class:`SimulatedSession`, for those completed before.

    Raises
    ------
    UserInputError
        An unfinished session already holds recorded blocks (run trial by trial, by
        ``--backend local``), or another process runs that participant now.
    """
    from hitl_study.study.runner import register
    from hitl_study.workflows.checkpoints import PolicyCheckpoints

    claims, skipped = {}, {}
    for pid in ids:
        existing = store.session_for(pid)
        if existing is not None and existing.status == SessionStatus.COMPLETED:
            skipped[pid] = SimulatedSession(pid, "skipped", False, 0, 0.0)
            continue
        if existing is not None and store.block(existing.id, 1) is not None:
            raise UserInputError(
                f"participant {pid!r} has an unfinished session recorded trial by trial (by "
                "--backend local): finish it with --backend local, then rerun with --backend ray",
                path=store.data_dir)
        register(store, loaded, pid, resume=existing is not None, synthetic=True,
                 checkpoints=PolicyCheckpoints())
        claims[pid] = {**store.records_of(pid), "redone": existing is not None}
    return claims, skipped


def run_claimed_session(files: dict[str, bytes], protocol_name: str,
                        checkpoints: dict[str, tuple[str, str, Any]], claim: dict, seed: int,
                        queue: Any = None) -> tuple[SimulatedSession, dict]:
    """A Ray task: run a claimed session into a scratch store; return it and its records.

    Parameters
    ----------
    files : dict
        Path relative to the protocol's folder -> the file's bytes (:func:`protocol_files`).
    protocol_name : str
        Which of ``files`` is the protocol.
    checkpoints : dict
        A controller's checkpoint path -> (SHA-256, file suffix, Ray object reference of the
        bytes).
    claim : dict
        The claimed session's records (:func:`claim_sessions`).
    seed : int
        Seed of the participants' draws.
    queue : queue-like, optional
        Receives each :class:`~hitl_study.study.apparatus.SessionStep`.

    Returns
    -------
    session : SimulatedSession
    records : dict
        :meth:`~hitl_study.study.store.Store.records_of` of the scratch store.
    """
    from hitl_study.study.protocol import load_protocol
    from hitl_study.study.store import Store

    use_shipped_checkpoints(checkpoints)
    participant = claim["session"]["participant"]
    with tempfile.TemporaryDirectory(prefix="hitl_study-session-") as scratch:
        folder = Path(scratch) / "protocol"
        for name, data in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_bytes(data)
        loaded = load_protocol(folder / protocol_name)
        with Store(Path(scratch) / "store") as store:
            store.adopt_session(claim, loaded.protocol.study)
            run = run_simulated_session(loaded, store, participant, seed, resume=True,
                                        progress=queue.put if queue is not None else None)
            records = store.records_of(participant)
    return dataclasses.replace(run, resumed=claim["redone"]), records


def protocol_files(loaded: Any) -> dict[str, bytes]:
    """The protocol file and the YAML forms it names from its folder, as a worker needs them.

    Returns
    -------
    dict
        Path relative to the protocol's folder -> the file's bytes.
    """
    from hitl_study.study.protocol import form_source, session_form_refs

    folder = loaded.path.parent
    files = {loaded.path.name: loaded.path.read_bytes()}
    for ref, _ in session_form_refs(loaded.protocol):
        source = Path(form_source(ref.form, folder))
        if source.is_file() and source.is_relative_to(folder):
            files[str(source.relative_to(folder))] = source.read_bytes()
    return files


def cached_checkpoint(digest: str, suffix: str, ref: Any) -> Path:
    """This machine's copy of a shipped checkpoint: fetched from Ray's object store once.

    Raises
    ------
    UserInputError
        The bytes fetched do not have the SHA-256 they were shipped under.
    """
    import ray

    from hitl_study.atomic import write_bytes_atomic
    from hitl_study.study.provenance import file_sha256

    copy = CHECKPOINT_CACHE / f"{digest}{suffix}"
    if copy.is_file() and file_sha256(copy) == digest:
        return copy
    write_bytes_atomic(copy, ray.get(ref))
    if file_sha256(copy) != digest:
        copy.unlink(missing_ok=True)
        raise UserInputError(f"the checkpoint shipped as SHA-256 {digest[:12]}... arrived with "
                             "other bytes", path=copy)
    return copy


def ship_checkpoints(files: dict[str, Path]) -> dict[str, tuple[str, str, Any]]:
    """Put each checkpoint file into Ray's object store (Ray initialised), keyed by SHA-256.

    Parameters
    ----------
    files : dict
        A request's path, as its controller names it -> the file on the driver's machine.

    Returns
    -------
    dict
        The same paths -> (SHA-256, file suffix, object reference): what
        :func:`use_shipped_checkpoints` installs on a worker.
    """
    import ray

    from hitl_study.study.provenance import file_sha256

    return {path: (file_sha256(file), file.suffix, ray.put(file.read_bytes()))
            for path, file in files.items()}


def use_shipped_checkpoints(shipped: dict[str, tuple[str, str, Any]]) -> None:
    """On a worker: make each shipped path name this machine's copy (:func:`cached_checkpoint`)."""
    from hitl_study.workflows.checkpoints import use_shipped_checkpoint

    for path, (digest, suffix, ref) in shipped.items():
        use_shipped_checkpoint(path, cached_checkpoint(digest, suffix, ref))


def _commit(store: Any, session: SimulatedSession, records: dict) -> SimulatedSession:
    """Commit a returned session when it completed; an unfinished one stays claimed, to rerun."""
    started = time.monotonic()
    if session.status == SessionStatus.COMPLETED:
        store.commit_session_records(records)
    return dataclasses.replace(session, seconds=session.seconds + time.monotonic() - started)


__all__ = ["CHECKPOINT_CACHE", "cached_checkpoint", "claim_sessions", "protocol_files",
           "run_claimed_session", "ship_checkpoints", "simulate_on_ray", "use_shipped_checkpoints"]
