"""Where independent units of simulated work run: this process, local worker processes, or Ray.

A unit is a call ``function(**kwargs)`` that returns a plain result (a trial's row) and writes
nothing: the driver collects the results in the order the units were given, so every backend
gives the same rows for the same seeds. ``local`` runs them here (``jobs`` 1) or in ``jobs``
worker processes; ``ray`` runs each as a Ray task, on a Ray instance this process starts with
``jobs`` CPUs, or on the cluster at ``address`` (docs/scale_out.md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from hitl_study.errors import UserInputError

BACKENDS = ("local", "ray")


def check_backend(backend: str, address: str | None) -> None:
    """Refuse an unknown backend, or an address without Ray, before anything runs."""
    if backend not in BACKENDS:
        raise UserInputError(f"--backend {backend!r}: expected {' or '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise UserInputError("--address names a Ray cluster: add --backend ray")
    if backend == "ray":
        import ray  # noqa: F401  (a missing extra is named here, in one line, before any work)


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
    """
    from rich.progress import track

    check_backend(backend, address)
    report = on_result or (lambda index, result: None)
    if backend == "ray":
        return _run_on_ray(function, units, jobs, address, description, show_progress, report)
    if jobs <= 1:
        results = []
        for index, unit in enumerate(track(units, description=description,
                                           disable=not show_progress)):
            results.append(function(**unit))
            report(index, results[-1])
        return results
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(function, **u): i for i, u in enumerate(units)}
        for future in track(as_completed(futures), total=len(futures), description=description,
                            disable=not show_progress):
            report(futures[future], future.result())
        return [f.result() for f in futures]


def _run_on_ray(function: Callable[..., Any], units: Sequence[dict], jobs: int,
                address: str | None, description: str, show_progress: bool,
                report: Callable[[int, Any], None]) -> list[Any]:
    """Each unit a Ray task (one CPU); results fetched as they finish, returned in order."""
    import ray
    from rich.progress import Progress

    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address} if address else {"num_cpus": jobs}
        ray.init(include_dashboard=False, log_to_driver=False, **options)
    try:
        remote = ray.remote(num_cpus=1)(function)
        refs = [remote.remote(**u) for u in units]
        order = {ref: i for i, ref in enumerate(refs)}
        results: list[Any] = [None] * len(refs)
        pending = list(refs)
        with Progress(disable=not show_progress) as progress:
            bar = progress.add_task(description, total=len(refs))
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    results[order[ref]] = ray.get(ref)
                    report(order[ref], results[order[ref]])
                    progress.advance(bar)
        return results
    finally:
        if started_here:
            ray.shutdown()


__all__ = ["BACKENDS", "check_backend", "run_units"]
