"""``hitl-study run``: one participant's session, with the apparatus its input names.

``standin`` drives the core's deterministic stand-in (a synthetic participant, no physics);
``keyboard`` and ``gamepad`` drive the PyBullet apparatus in real time with a person at the device,
the experimenter's keys and the forms in this terminal.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

INPUTS = ("keyboard", "gamepad", "standin")
KEYS_LINE = ("keys: s success, f failure, r required reset, q requested reset, "
             "p pause/resume, k skip familiarization, a abort")


def build_apparatus(loaded: Any, participant: str, input_: str, *, gui: bool, mapping: str,
                    tick_sleep_s: float) -> tuple[Any, Any, Any]:
    """The apparatus, respondent and experimenter input of a session.

    Parameters
    ----------
    loaded : LoadedProtocol
    participant : str
        Seeds the stand-in's participant.
    input_ : str
        One of :data:`INPUTS`.
    gui : bool
        Open the PyBullet viewer (keyboard and gamepad).
    mapping : str
        Gamepad mapping name or YAML file.
    tick_sleep_s : float
        Stand-in only: seconds to sleep per tick.

    Returns
    -------
    (apparatus, respondent, experimenter)
        ``experimenter`` is None for the stand-in.
    """
    hz = loaded.protocol.control_hz
    if input_ == "standin":
        from hitl_study.study.standin import StandInApparatus, StandInRespondent

        apparatus = StandInApparatus(hz, participant_seed=zlib.crc32(participant.encode()),
                                     tick_sleep_s=tick_sleep_s)
        return apparatus, StandInRespondent(), None
    from hitl_study.operators.human import TerminalExperimenter, TerminalRespondent
    from hitl_study.workflows.sim_apparatus import DeviceInput, SimApparatus

    if input_ == "keyboard":
        from hitl_study.devices import KeyboardDevice

        source = DeviceInput(lambda scene: KeyboardDevice(client=scene.world.client))
    else:
        from hitl_study.devices import GamepadDevice

        source = DeviceInput(lambda scene: GamepadDevice(mapping))
    apparatus = SimApparatus(source, control_hz=hz, gui=gui, realtime=True)
    experimenter = TerminalExperimenter()
    return apparatus, TerminalRespondent(experimenter), experimenter


def run_participant(loaded: Any, data: Path, participant: str, input_: str, *,
                    gui: bool = False, mapping: str = "extreme3d", resume: bool = False,
                    skip_familiarization: bool = False, tick_sleep_s: float = 0.0,
                    progress: Callable[[str], None] = print) -> Any:
    """Run (or resume) one participant's session into the store at ``data``.

    Parameters
    ----------
    loaded : LoadedProtocol
        A checked protocol (:func:`~hitl_study.study.preflight.validate_protocol`).
    data : Path
        The study's data directory.
    participant : str
        A checked participant id.
    input_ : str
        One of :data:`INPUTS`.
    gui, mapping, tick_sleep_s
        See :func:`build_apparatus`.
    resume, skip_familiarization : bool
        As :func:`~hitl_study.study.runner.run_session`.
    progress : callable
        Receives each line to show (the experimenter's keys first, then the runner's progress).

    Returns
    -------
    SessionSummary
    """
    from hitl_study.study.runner import run_session
    from hitl_study.study.store import Store

    if input_ == "gamepad":
        from hitl_study.devices.mapping import load_gamepad_mapping

        load_gamepad_mapping(mapping)  # a bad mapping file fails here, not once the session exists
    apparatus, respondent, experimenter = build_apparatus(
        loaded, participant, input_, gui=gui, mapping=mapping, tick_sleep_s=tick_sleep_s)
    if experimenter is not None:
        progress(KEYS_LINE)
    try:
        with Store(data) as store:
            return run_session(loaded, store, participant, apparatus, respondent, experimenter,
                               resume=resume, synthetic=input_ == "standin",
                               skip_familiarization=skip_familiarization,
                               progress=lambda step: progress(step.line()))
    finally:
        if experimenter is not None:
            experimenter.restore()
        apparatus.close()
