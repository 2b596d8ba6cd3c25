"""A simulated participant: follows a task's phase plan through a method's device axes and buttons.

It never produces a twist: each control tick it returns a :class:`~hitl_study.devices.base.DeviceState`
(stick deflections and buttons) that the method's controller turns into motion, like a person's
hand on the joystick. docs/simulated_participants.md describes the model and its sources.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hitl_study.control.base import Controller
from hitl_study.devices.base import (
    AXIS_TWIST,
    AXIS_X,
    AXIS_Y,
    BUTTON_GRIPPER_CLOSE,
    BUTTON_GRIPPER_OPEN,
    BUTTON_MODE,
    DeviceState,
)
from hitl_study.operators.model import (
    POSITION_SCALE_M,
    ROTATION_SCALE_RAD,
    ModeModel,
    probe_mode,
    rotated_state,
    solve_deflections,
    to_device_values,
)
from hitl_study.operators.params import ParticipantParams
from hitl_study.sim.state import RobotState
from hitl_study.sim.tasks.base import Phase

# The participants' flight stick (Logitech Extreme 3D Pro): stick x / y and twist.
JOYSTICK_AXES = (AXIS_X, AXIS_Y, AXIS_TWIST)
GRASP_GIVE_UP_S = 3.5  # closing this long without holding the object: a failed grasp
RETREAT_M = 0.06  # after letting go, lift the hand clear before the next step
STEER_SATURATION_RAD = np.radians(25.0)
_DONE, _SWITCH = 0.8, 1.0  # reducible error (in phase tolerances) below which a mode is "done"


@dataclass
class _Command:
    """A held command: axis values, until ``until_s``; then idle until ``wait_until_s``."""

    axes: dict
    until_s: float
    wait_until_s: float


def phase_errors(phase: Phase, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
    """Position error (base frame, m) and orientation error (tool frame rotation vector, rad)."""
    e_p = np.asarray(phase.target_position, dtype=float) - np.asarray(state.ee_position)
    if phase.target_quaternion is None:
        return e_p, np.zeros(3)
    current = Rotation.from_quat(state.ee_quaternion)
    return e_p, (current.inv() * Rotation.from_quat(phase.target_quaternion)).as_rotvec()


class SimulatedParticipant:
    """A person at the joystick, simulated.

    Parameters
    ----------
    params : ParticipantParams
        The participant's draw (:func:`~hitl_study.operators.params.draw_participant`).
    seed : int
        Seeds the participant's moment-to-moment noise (mixed with each trial's seed).
    control_hz : float
        Tick rate of :meth:`act`.
    device_axes : tuple of str
        Axes the participant's device has (the flight stick's by default); a method's other axes
        are out of reach.

    Attributes
    ----------
    wants_reset : bool
        Set when the participant is stuck and asks for a reset (cleared by :meth:`after_reset`).
    events : list of (kind, data)
        Things worth logging since the last :meth:`take_events` (phase changes, slips, switches).
    """

    def __init__(self, params: ParticipantParams, seed: int = 0, control_hz: float = 30.0,
                 device_axes: tuple[str, ...] = JOYSTICK_AXES) -> None:
        self.params = params
        self.seed = int(seed)
        self.dt = 1.0 / control_hz
        self.device_axes = tuple(device_axes)
        self.controller: Controller | None = None
        self.events: list[tuple[str, dict]] = []
        self._trial_counter = 0
        self.start_trial(0)

    # ------------------------------------------------------------------ lifecycle
    def begin_block(self, controller: Controller) -> None:
        """Use ``controller`` from now on (its axes per mode are probed as needed)."""
        self.controller = controller
        self.axes_per_mode = [
            tuple(a for a in controller.axes_used(m) if a in self.device_axes)
            for m in range(controller.n_modes)
        ]

    def start_trial(self, seed: int) -> None:
        """A new trial: fresh perception, plan tracking and noise stream."""
        self._trial_counter += 1
        self.rng = np.random.default_rng([self.seed, int(seed) & 0xFFFFFFFF, self._trial_counter])
        self.t = 0.0
        self.after_reset()

    def after_reset(self) -> None:
        """The scene was put back (robot home): forget the plan state, keep the noise stream."""
        self._buffer: deque = deque()
        self._key: tuple[str, str] | None = None
        self._target: Phase | None = None
        self._retreat: Phase | None = None
        self._command: _Command | None = None
        self._pause_until = -1.0
        self._switch_at: float | None = None
        self._gripper: tuple[str, float, Phase] | None = None  # (close | open, since_s, phase)
        self._slip_at: float | None = None
        self._slip_until = -1.0
        self._buttons: dict[str, bool] = {}
        self._best_error = np.inf
        self._last_progress = self.t
        self._phases_done = 0
        self.wants_reset = False

    def take_events(self) -> list[tuple[str, dict]]:
        """Events since the last call."""
        events, self.events = self.events, []
        return events

    # ------------------------------------------------------------------ perception
    def _perceive(self, state: RobotState, plan: list[Phase]) -> tuple[RobotState, list[Phase]]:
        self._buffer.append((self.t, state, plan))
        horizon = self.t - self.params.reaction_time_s
        while len(self._buffer) > 1 and self._buffer[1][0] <= horizon:
            self._buffer.popleft()
        _, seen_state, seen_plan = self._buffer[0]
        return seen_state, seen_plan

    def _noisy(self, e_p: np.ndarray, e_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        sd_p = p.perception_noise_m + 0.03 * np.linalg.norm(e_p)
        sd_r = np.radians(p.perception_noise_deg) + 0.03 * np.linalg.norm(e_r)
        return e_p + self.rng.normal(0, sd_p, 3), e_r + self.rng.normal(0, sd_r / np.sqrt(3), 3)

    # ------------------------------------------------------------------ plan tracking
    def _current(self, state: RobotState, plan: list[Phase]) -> Phase | None:
        if self._retreat is not None:
            return self._retreat
        if not plan:
            self._key = None
            return None
        keys = [(ph.name, ph.object) for ph in plan]
        if self._key not in keys:
            self._key, self._target = keys[0], None
        phase = plan[keys.index(self._key)]
        moved = self._target is not None and np.linalg.norm(
            np.asarray(phase.target_position) - self._target.target_position) > 0.03
        if self._target is None or (moved and state.grasped_object != phase.object):
            self._target = phase  # latched: a target that follows the hand would recede
        return self._target

    def _advance(self, plan: list[Phase]) -> None:
        keys = [(ph.name, ph.object) for ph in plan]
        i = keys.index(self._key) if self._key in keys else -1
        self._key = keys[i + 1] if 0 <= i < len(keys) - 1 else None
        self._target = None
        self._phases_done += 1
        self._progress()

    def _progress(self) -> None:
        self._last_progress = self.t
        self._best_error = np.inf

    # ------------------------------------------------------------------ acting
    def act(self, state: RobotState, plan: list[Phase]) -> DeviceState:
        """One control tick: what the participant does with the device.

        Parameters
        ----------
        state : RobotState
            The robot now (the participant sees it one reaction time late).
        plan : list of Phase
            The task's plan from the current object poses (also seen late).

        Returns
        -------
        DeviceState
            Axes of the current mode that the device has, and the mode / gripper buttons.
        """
        if self.controller is None:
            raise RuntimeError("SimulatedParticipant.act() before begin_block()")
        seen, seen_plan = self._perceive(state, plan)
        try:
            return self._decide(seen, seen_plan)
        finally:
            self.t += self.dt

    def _emit(self, axes: dict, buttons: dict) -> DeviceState:
        self._buttons = dict(buttons)
        return DeviceState(axes=axes, buttons=buttons)

    def _decide(self, state: RobotState, plan: list[Phase]) -> DeviceState:
        p, t = self.params, self.t
        if self._switch_at is not None:
            if t < self._switch_at:  # the switch cost: deciding, finding the button
                return self._emit({}, {})
            self._switch_at = None
            self._pause_until = t + p.reaction_time_s
            return self._emit({}, {BUTTON_MODE: True})
        if t < self._slip_until:
            return self._emit({}, {BUTTON_GRIPPER_OPEN: True})
        if t - self._last_progress > p.stuck_after_s and not self.wants_reset:
            self.wants_reset = True
            self.events.append(("participant_stuck", {"phase": self._key and self._key[0]}))
        if t < self._pause_until:
            return self._emit({}, {})
        phase = self._current(state, plan)
        if phase is None:
            return self._emit({}, {})
        held = state.grasped_object
        if self._slip_at is not None and t >= self._slip_at:
            self._slip_at = None
            if held is not None:
                self._slip_until = t + 0.5
                self.events.append(("slip", {"object": held}))
                return self._emit({}, {BUTTON_GRIPPER_OPEN: True})
        if self._gripper is not None:
            return self._operate_gripper(state, plan, phase)
        e_p, e_r = self._noisy(*phase_errors(phase, state))
        tol_p = phase.position_tolerance_m
        tol_r = np.radians(phase.orientation_tolerance_deg)
        error = max(np.linalg.norm(e_p) / tol_p, np.linalg.norm(e_r) / tol_r if
                    phase.target_quaternion is not None else 0.0)
        if error < self._best_error * 0.9:
            self._best_error = error
            self._last_progress = t
        if error < 1.0:
            self._command = None
            return self._reached(state, plan, phase)
        return self._move(state, phase, e_p, e_r, tol_p, tol_r, error)

    def _reached(self, state: RobotState, plan: list[Phase], phase: Phase) -> DeviceState:
        if phase is self._retreat:
            self._retreat = None
            self._progress()
            return self._emit({}, {})
        want = phase.gripper
        if want == "close" and state.grasped_object != phase.object:
            self._gripper = ("close", self.t, phase)
            return self._emit({}, {BUTTON_GRIPPER_CLOSE: True})
        if want == "open" and (state.gripper_opening < 0.9 or state.grasped_object is not None):
            self._gripper = ("open", self.t, phase)
            return self._emit({}, {BUTTON_GRIPPER_OPEN: True})
        self.events.append(("phase_done", {"phase": phase.name, "object": phase.object}))
        if phase.name == "lift" and state.grasped_object == phase.object:
            if self.rng.random() < self.params.drop_probability:
                self._slip_at = self.t + self.rng.uniform(1.0, 4.0)
        self._advance(plan)
        self._pause_until = self.t + self.params.reaction_time_s  # see it is done, then go on
        return self._emit({}, {})

    def _operate_gripper(self, state: RobotState, plan: list[Phase], current: Phase) -> DeviceState:
        kind, since, phase = self._gripper
        elapsed = self.t - since
        if kind == "close":
            if state.grasped_object == phase.object:
                self._gripper = None
                self.events.append(("grasped", {"object": phase.object}))
                self._advance(plan)
                return self._emit({}, {})
            if elapsed > GRASP_GIVE_UP_S or (elapsed > 1.0 and state.gripper_opening < 0.03):
                # missed: open, back off and try the approach again
                self._gripper = ("open", self.t, current)
                self.events.append(("grasp_missed", {"object": phase.object}))
                self._key, self._target = None, None
                return self._emit({}, {BUTTON_GRIPPER_OPEN: True})
            return self._emit({}, {BUTTON_GRIPPER_CLOSE: True})
        if state.gripper_opening > 0.9 and state.grasped_object is None or elapsed > 5.0:
            self._gripper = None
            if phase.gripper == "open":
                self.events.append(("released", {"object": phase.object}))
                if self._key == (phase.name, phase.object):
                    self._advance(plan)
                else:  # the plan has moved on (the object is in its goal)
                    self._key, self._target = None, None
                    self._phases_done += 1
                    self._progress()
            pos = np.asarray(state.ee_position, dtype=float)
            self._retreat = Phase("lift", phase.object, pos + [0.0, 0.0, RETREAT_M], None, None,
                                  0.02, 180.0)
            return self._emit({}, {})
        return self._emit({}, {BUTTON_GRIPPER_OPEN: True})

    # ------------------------------------------------------------------ moving
    def _models(self, state: RobotState) -> list[ModeModel]:
        controller = self.controller
        return [probe_mode(controller, m, state, self.axes_per_mode[m], self._buttons)
                for m in range(controller.n_modes)]

    def _steering(self, model: ModeModel, state: RobotState, e_h: np.ndarray) -> tuple[int, float] | None:
        """An axis that turns the direction of travel towards ``e_h`` (unit, horizontal), if any.

        Returns (axis index, misalignment in rad with its sign for the axis), from probing the
        translation axes again on the state turned a little by each rotating axis.
        """
        lin_axes = np.linalg.norm(model.linear[:2], axis=0) > 1e-6
        if not lin_axes.any():
            return None

        def alignment(m: ModeModel) -> float:
            cols = m.linear[:2, lin_axes]
            norms = np.linalg.norm(cols, axis=0)
            # forward or backward: whichever needs the smaller turn
            return float(np.max(np.abs(e_h[:2] @ cols) / np.maximum(norms, 1e-9)))

        now = alignment(model)
        best = None
        for j in np.flatnonzero(model.rotates() & ~lin_axes):
            step = model.angular[:, j] * 0.2
            plus = alignment(probe_mode(self.controller, model.mode, rotated_state(state, step),
                                        model.axes, self._buttons))
            minus = alignment(probe_mode(self.controller, model.mode, rotated_state(state, -step),
                                         model.axes, self._buttons))
            if max(plus, minus) > now + 1e-4:
                angle = float(np.arccos(np.clip(now, -1.0, 1.0)))
                signed = angle if plus > minus else -angle
                if best is None or abs(plus - minus) > best[2]:
                    best = (int(j), signed, abs(plus - minus))
        return None if best is None else (best[0], best[1])

    def _reducible(self, model: ModeModel, e: np.ndarray, scale: np.ndarray, steer: bool) -> float:
        """How much of the error (in phase tolerances) the mode's axes can take away."""
        cols = np.vstack([model.linear, model.angular]) / scale[:, None]
        if steer:
            cols = np.hstack([cols, np.array([[1, 0], [0, 1], [0, 0], [0, 0], [0, 0], [0, 0]]) /
                              scale[:, None]])
        cols = cols[:, np.linalg.norm(cols, axis=0) > 1e-9]
        if cols.size == 0:
            return 0.0
        coef, *_ = np.linalg.lstsq(cols, e, rcond=None)
        return float(np.linalg.norm(cols @ coef))

    def _move(self, state: RobotState, phase: Phase, e_p: np.ndarray, e_r: np.ndarray,
              tol_p: float, tol_r: float, error: float) -> DeviceState:
        p, t = self.params, self.t
        grip = {}
        if phase.gripper == "open" and state.gripper_opening < 0.9 and state.grasped_object is None:
            grip = {BUTTON_GRIPPER_OPEN: True}
        cmd = self._command
        if cmd is not None and t < cmd.until_s:
            return self._emit(cmd.axes, grip)
        if cmd is not None and t < cmd.wait_until_s:
            return self._emit({}, grip)
        models = self._models(state)
        mode = self.controller.mode
        scale = np.array([tol_p] * 3 + [tol_r] * 3)
        e = np.concatenate([e_p, e_r]) / scale
        horizontal = np.array([e_p[0], e_p[1], 0.0])
        far = np.linalg.norm(horizontal) > max(3 * tol_p, 0.02)
        e_h = horizontal / max(np.linalg.norm(horizontal), 1e-9)
        steer_now = self._steering(models[mode], state, e_h) if far else None
        reducible = [self._reducible(m, e, scale, steer=(i == mode and steer_now is not None))
                     for i, m in enumerate(models)]
        if len(models) > 1 and reducible[mode] < _DONE:
            others = [i for i in range(len(models)) if i != mode]
            best = max(others, key=lambda i: reducible[i])
            if reducible[best] > max(_SWITCH, reducible[mode]):
                self._command = None
                self._switch_at = t + p.switch_cost_s
                return self._emit({}, grip)
        model = models[mode]
        desired = np.concatenate([e_p / POSITION_SCALE_M, e_r / ROTATION_SCALE_RAD]) / p.time_constant_s
        fixed = {}
        if steer_now is not None:
            j, angle = steer_now
            fixed[j] = float(np.clip(angle / STEER_SATURATION_RAD, -1, 1)) * p.max_deflection
        u = solve_deflections(model, desired, p.max_deflection, fixed)
        used = np.abs(u) > 1e-3
        noise = self.rng.normal(0.0, 1.0, u.shape) * (p.noise_gain * np.abs(u) + p.noise_floor)
        u = np.clip(u + noise * used, -1.0, 1.0)
        values = to_device_values(model, u)
        axes = {a: float(v) for a, v in zip(model.axes, values) if v != 0.0}
        if error < p.near_factor:  # close in: a short correction, then wait and look
            self._command = _Command(axes, t + p.burst_s, t + p.burst_s + p.wait_s)
        else:
            self._command = _Command(axes, t + p.decision_interval_s, t + p.decision_interval_s)
        return self._emit(axes, grip)
