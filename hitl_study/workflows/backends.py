"""Where independent units of simulated work run: this process, local worker processes, or Ray.

A unit is a call ``function(**kwargs)`` that returns a plain result (a trial's row) and writes
nothing: the driver collects the results in the order the units were given, so every backend
gives the same rows for the same seeds. ``local`` runs them here (``jobs`` 1) or in ``jobs``
worker processes; ``ray`` runs each as a Ray task, on a Ray instance this process starts with
``jobs`` CPUs, or on the cluster at ``address`` (docs/scale_out.md).
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from hitl_study.errors import UserInputError
from hitl_study.workflows.failures import UnitFailures, future_results, ray_results, unit_label

BACKENDS = ("local", "ray")


def check_backend(backend: str, address: str | None) -> None:
    """Refuse an unknown backend, an address without Ray or one nothing answers on, before
    anything runs."""
    if backend not in BACKENDS:
        raise UserInputError(f"--backend {backend!r}: expected {' or '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise UserInputError("--address names a Ray cluster: add --backend ray")
    if backend == "ray":
        import ray  # noqa: F401  (a missing extra is named here, in one line, before any work)
        if address is not None:
            _check_reachable(address)


@contextmanager
def ray_instance(jobs: int, address: str | None) -> Iterator[None]:
    """Ray for the length of one run, on the cluster at ``address`` or started here.

    An instance this process already initialised is used as it is. One started or joined here
    is left at the end (a started one stops; a cluster keeps running).

    Parameters
    ----------
    jobs : int
        CPUs of the instance started here (ignored with ``address``).
    address : str, optional
        A running Ray cluster (``ray start --head`` prints it).

    Raises
    ------
    UserInputError
        No Ray cluster answers at ``address``.
    """
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address} if address else {"num_cpus": jobs}
        try:
            ray.init(include_dashboard=False, log_to_driver=False, **options)
        except ConnectionError as exc:
            raise UserInputError(f"--address {address}: {_why_not_connected(exc)}") from None
    try:
        yield
    finally:
        if started_here:
            ray.shutdown()


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Refuse an address nothing listens on, in one line, before ``ray.init``: Ray itself keeps
    retrying such an address for many minutes."""
    if address == "auto":  # Ray finds the cluster this machine belongs to
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise UserInputError(f"--address {address}: expected HOST:PORT (what `ray start --head` prints)")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise UserInputError(f"--address {address}: nothing answers there ({exc.strerror or exc}); "
                             "start a cluster with `ray start --head` (docs/scale_out.md)") from None


def _why_not_connected(exc: ConnectionError) -> str:
    """One line on why Ray could not join a cluster (its own error is many lines long)."""
    if "AuthToken" in str(exc.__cause__):
        # `ray start` turns token authentication on: the driver must present the cluster's token
        return ("the Ray cluster refused this process's token: set RAY_AUTH_MODE=token, with the "
                "head's token in ~/.ray/auth_token or RAY_AUTH_TOKEN (docs/scale_out.md)")
    return "no Ray cluster answers there; start one with `ray start --head` (docs/scale_out.md)"


def run_units(function: Callable[..., Any], units: Sequence[dict], *, backend: str = "local",
              jobs: int = 1, address: str | None = None, description: str = "units",
              show_progress: bool = True,
              on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
    """``[function(**u) for u in units]`` on ``backend``, with one progress bar.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled to the workers).
    units : sequence of dict
        Keyword arguments of each call.
    backend : {"local", "ray"}
    jobs : int
        Local worker processes, or the CPUs of the Ray instance started here (ignored with
        ``address``: the cluster has its own).
    address : str, optional
        A running Ray cluster (``ray start --head`` prints it); None starts one here.
    description : str
        The progress bar's label.
    on_result : callable, optional
        ``on_result(index, result)`` in this process as each unit finishes (in the order they
        finish): a resumable caller commits each result before the next arrives.

    Returns
    -------
    list
        The results, in the order of ``units``.

    Raises
    ------
    WorkerError, UserInputError
        With local processes or Ray, units that raised, once all the others have finished (and
        been handed to ``on_result``): :mod:`hitl_study.workflows.failures`.
    """
    from rich.progress import track

    check_backend(backend, address)
    report = on_result or (lambda index, result: None)
    kept = "kept" if on_result else None
    if backend == "ray":
        return _run_on_ray(function, units, jobs, address, description, show_progress, report,
                           kept)
    if jobs <= 1:
        results = []
        for index, unit in enumerate(track(units, description=description,
                                           disable=not show_progress)):
            results.append(function(**unit))
            report(index, results[-1])
        return results
    failures = UnitFailures("units")
    results: list[Any] = [None] * len(units)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(function, **u): i for i, u in enumerate(units)}
        labels = {f: unit_label(units[i]) for f, i in futures.items()}
        finished = future_results(labels, failures)
        for future, result in track(finished, total=len(futures), description=description,
                                    disable=not show_progress):
            results[futures[future]] = result
            report(futures[future], result)
    failures.raise_if_any(len(units), kept)
    return results


def _run_on_ray(function: Callable[..., Any], units: Sequence[dict], jobs: int,
                address: str | None, description: str, show_progress: bool,
                report: Callable[[int, Any], None], kept: str | None) -> list[Any]:
    """Each unit a Ray task (one CPU); results fetched as they finish, returned in order."""
    import ray
    from rich.progress import Progress

    failures = UnitFailures("units")
    with ray_instance(jobs, address):
        remote = ray.remote(num_cpus=1)(function)
        refs = [remote.remote(**u) for u in units]
        order = {ref: i for i, ref in enumerate(refs)}
        results: list[Any] = [None] * len(refs)
        with Progress(disable=not show_progress) as progress:
            bar = progress.add_task(description, total=len(refs))
            labels = {ref: unit_label(units[i]) for ref, i in order.items()}
            for ref, result in ray_results(labels, failures):
                results[order[ref]] = result
                report(order[ref], result)
                progress.advance(bar)
    failures.raise_if_any(len(units), kept)
    return results


__all__ = ["BACKENDS", "check_backend", "ray_instance", "run_units"]
