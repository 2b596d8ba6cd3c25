"""Orientation sources for shared control: who proposes the end effector's target orientation.

An :class:`OrientationSource` has ``target(observation) -> 3x3 rotation or None`` (``None``: no
proposal this tick) and may report the duration of its last call in ``latency_s`` (a policy
that times its own inference). :meth:`~OrientationSource.bind` hands it the scene, the
operator's plan phase and the loaded checkpoint before a block.

A *source type* (:class:`SourceType`) is registered by name in :data:`hitl_study.registry.SOURCES`:
how to build the source from its settings, the settings class it reads, and the checkpoint it
needs per task. ``hold`` and ``fixed`` ship here, the plan oracle in :mod:`hitl_study.control.oracle`
and the two diffusion policies in :mod:`hitl_study.control.policy_source`; plugins add more through
the ``hitl_study.sources`` entry-point group. A YAML file only names a registered type, never an
importable path: a protocol file cannot run code (docs/control.md).
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.errors import UserInputError, echo
from hitl_study.registry import SOURCES
from hitl_study.types import CheckpointRequest, RobotState


class OrientationSource(ABC):
    """Proposes a target orientation (base frame) from an observation.

    Attributes
    ----------
    latency_s : float or None
        Wall time of the call that produced the last target, when the source measures it itself
        (None: the controller times :meth:`target`).
    """

    latency_s: float | None = None

    @abstractmethod
    def target(self, observation: Any) -> np.ndarray | None:
        """A 3x3 rotation matrix (base frame), or None for "no proposal"."""

    def bind(self, scene: Any, operator_phase: Callable[[], Any] | None = None,
             checkpoint: Any = None) -> None:
        """Before a block: the scene, the operator's current plan phase (a simulated participant
        can say; a person cannot) and the checkpoint :meth:`SourceType.checkpoint_request` asked
        for, loaded. The base reads none of them."""

    def reset(self) -> None:
        """Forget what the last trial left (called with the controller's reset)."""

    # Asynchronous use (the shared controller's ``asynchronous``): on the ticks that are due, the
    # control thread captures and a background thread infers. The base infers from the
    # observation itself, every tick.
    def due(self) -> bool:
        """Whether this tick asks for a new target (advances the source's cadence)."""
        return True

    def capture(self, observation: Any) -> Any:
        """What :meth:`infer` needs of this tick, taken in the thread that steps the simulation."""
        return observation

    def infer(self, captured: Any) -> np.ndarray | None:
        """The target from a :meth:`capture` (any thread)."""
        return self.target(captured)


class FixedOrientation(OrientationSource):
    """Always proposes the same orientation.

    Parameters
    ----------
    quaternion : sequence of 4 float
        Target orientation, scalar-last (x, y, z, w), base frame.
    """

    def __init__(self, quaternion: Sequence[float]) -> None:
        self.matrix = Rotation.from_quat(np.asarray(quaternion, dtype=float)).as_matrix()

    def target(self, observation: Any) -> np.ndarray:
        return self.matrix


class HoldOrientation(OrientationSource):
    """Proposes the orientation the end effector had in the first observation it sees.

    The observation must be a :class:`~hitl_study.types.RobotState` (the default observation of
    the shared controller). ``reset()`` forgets the held orientation.
    """

    def __init__(self) -> None:
        self.matrix: np.ndarray | None = None

    def reset(self) -> None:
        self.matrix = None

    def target(self, observation: RobotState) -> np.ndarray:
        if self.matrix is None:
            self.matrix = Rotation.from_quat(observation.ee_quaternion).as_matrix()
        return self.matrix


def _no_checkpoint(config: Any, task: str) -> CheckpointRequest | None:
    return None


@dataclass(frozen=True)
class SourceType:
    """A registered kind of orientation source.

    Attributes
    ----------
    build : callable
        ``config -> OrientationSource``, from the controller's settings.
    settings : type or None
        The settings class whose fields the source reads; a method's controller config inherits
        it (None: the source reads nothing of its own, or only ``target_quaternion``).
    checkpoint : callable
        ``(config, task) -> CheckpointRequest or None``: the trained-weights file it needs.
    """

    build: Callable[[Any], OrientationSource]
    settings: type | None = None
    checkpoint: Callable[[Any, str], CheckpointRequest | None] = _no_checkpoint

    def __call__(self, config: Any) -> OrientationSource:
        return self.build(config)

    def checkpoint_request(self, config: Any, task: str) -> CheckpointRequest | None:
        return self.checkpoint(config, task)


SOURCES.add("hold", SourceType(lambda config: HoldOrientation()))
SOURCES.add("fixed", SourceType(lambda config: FixedOrientation(config.target_quaternion)))


def source_type(name: str) -> SourceType:
    """The registered source type ``name`` (a plugin's bare factory is wrapped as one)."""
    entry = SOURCES.get(name)
    return entry if isinstance(entry, SourceType) else SourceType(entry)


def check_source_name(name: str, quaternion: Sequence[float] | None) -> None:
    """Refuse a ``source`` parameter of ``shared_orientation`` that it cannot build (at config time).

    Raises
    ------
    UserInputError
        Unknown name (the known ones listed), a source type with settings of its own (the method of
        the same name has them), or ``fixed`` without ``target_quaternion``.
    """
    if name not in SOURCES:
        plain = [n for n in SOURCES.names() if source_type(n).settings is None]
        raise UserInputError(
            f"controller parameter 'source' = {echo(name)}: expected a registered orientation "
            f"source ({', '.join(plain)}; plugins add more)", key="source")
    if source_type(name).settings is not None:
        raise UserInputError(
            f"controller parameter 'source' = {echo(name)}: this source has settings of its own; "
            f"use the controller {name!r}", key="source")
    if name == "fixed" and quaternion is None:
        raise UserInputError("controller parameter 'target_quaternion' is needed by source 'fixed'",
                             key="target_quaternion")


def resolve_source(config: Any) -> OrientationSource:
    """Build the orientation source a ``shared_orientation`` config names.

    Parameters
    ----------
    config : SharedOrientationConfig
        ``config.source`` names a type in :data:`~hitl_study.registry.SOURCES`; it is built from
        the whole config (``fixed`` reads ``target_quaternion``).

    Returns
    -------
    OrientationSource

    Raises
    ------
    UserInputError
        Unknown name, or a plugin's factory that returned no :class:`OrientationSource`.
    """
    check_source_name(config.source, config.target_quaternion)
    source = source_type(config.source)(config)
    if not isinstance(source, OrientationSource):
        raise UserInputError(f"orientation source {config.source!r} built a "
                             f"{type(source).__name__}, not an OrientationSource", key="source")
    return source


def timed_target(source: OrientationSource, observation: Any) -> tuple[np.ndarray | None, float]:
    """Call ``source.target``; return the target and its latency (the source's own ``latency_s``
    when it reports one, else the measured wall time), seconds."""
    start = time.perf_counter()
    target = source.target(observation)
    elapsed = time.perf_counter() - start
    reported = source.latency_s
    return target, float(reported) if reported is not None else elapsed


class AsyncTargets:
    """Runs a source in a background thread on the newest observation; the last result is held.

    ``submit`` replaces the pending observation (older ones are dropped, never queued), so when
    inference is slower than the control loop the loop keeps using the latest finished target.
    An exception in the source is re-raised by the next :meth:`latest` call.
    """

    def __init__(self, source: OrientationSource) -> None:
        self.source = source
        self._cond = threading.Condition()
        self._pending: Any = None
        self._has_pending = False
        self._stopping = False
        self._error: BaseException | None = None
        self.target: np.ndarray | None = None
        self.latency_s = float("nan")
        self.completed = 0
        self._thread = threading.Thread(target=self._run, name="orientation-source", daemon=True)
        self._thread.start()

    def submit(self, observation: Any) -> None:
        """Hand the newest observation to the worker."""
        with self._cond:
            self._pending = observation
            self._has_pending = True
            self._cond.notify()

    def latest(self) -> tuple[np.ndarray | None, float]:
        """The newest finished target and its latency (NaN before the first)."""
        with self._cond:
            if self._error is not None:
                raise self._error
            return self.target, self.latency_s

    def wait(self, completed: int, timeout_s: float = 5.0) -> bool:
        """Block until ``completed`` inferences have finished (tests, warm-up); False on timeout."""
        with self._cond:
            return self._cond.wait_for(
                lambda: self.completed >= completed or self._error is not None, timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._has_pending or self._stopping)
                if self._stopping:
                    return
                observation, self._has_pending = self._pending, False
            try:
                target, latency = timed_target(self.source, observation)
            except BaseException as exc:  # surfaced in the control thread by latest()
                with self._cond:
                    self._error = exc
                    self._cond.notify_all()
                return
            with self._cond:
                self.target, self.latency_s = target, latency
                self.completed += 1
                self._cond.notify_all()

    def close(self) -> None:
        """Stop the worker (waits for a running inference to finish)."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        self._thread.join(timeout=10.0)
