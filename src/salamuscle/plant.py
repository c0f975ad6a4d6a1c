"""The stepping entry to the engine: the robot in water advanced step by step, joint
torques in, state out, for one robot or a batch.

`simulate` runs a whole swim in one compiled call, its controller (the muscles, the PD
law) inside the engine. A controller that lives outside (the robot's head computing its
muscles over CAN, `salamuscle.robot`) needs the body alone: a `Plant` holds its state and
`step(torques, steps)` advances it by ``steps`` engine steps with the actuated joints'
torques held, on the same kernels as `simulate` (its torque mode). Springs of the tail,
mechanical stops and water act as in `simulate`.

Each call starts the integrator afresh from the state it was given: BDF2's first step of a
call is an Euler step (the engine's start), so a plant stepped one step at a time is first
order; step several engine steps per call where accuracy matters.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.engine.batch import TORQUE_APPLIED, TORQUE_CMD, TORQUE_NEXT, TORQUE_SWITCH
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import JointLimits
from salamuscle.model.water import Water
from salamuscle.simulate import DEFAULT_DT, DEFAULT_INTEGRATOR, simulate_inputs_for_torque


@dataclass(frozen=True)
class PlantState:
    """The state of P robots at ``time`` (s): ``head_pose`` (P, 3) snout-tip x, y (m) and
    heading (rad); ``head_velocity`` (P, 3) their rates in the world; ``joint_angles`` and
    ``joint_velocities`` (P, n_joints_all) rad and rad/s, actuated joints first; ``points``
    (P, n_links + 1, 2) m, snout tip, joints, tail tip; ``commanded`` and ``applied``
    (P, n_actuated) N*m, the motors' commands and the torques they apply; ``ok`` (P,) False
    once a robot's state stopped being finite."""

    time: float
    head_pose: np.ndarray
    head_velocity: np.ndarray
    joint_angles: np.ndarray
    joint_velocities: np.ndarray
    points: np.ndarray
    commanded: np.ndarray
    applied: np.ndarray
    ok: np.ndarray


class Plant:
    """``n_robots`` copies of ``robot`` in ``water``, stepped by ``dt`` s with
    ``integrator``, with ``motor_armature`` (kg*m^2) on its actuated joints (as `simulate`),
    whose motors follow their commanded torques with a first-order lag of
    ``motor_time_constant`` s (0: at once), starting straight and at rest unless
    ``initial_angles`` / ``initial_velocities`` (n_joints_all,) or (P, n_joints_all) are
    given (the head then moves so that the body has no momentum, as in `simulate`)."""

    def __init__(
        self,
        robot: Robot,
        n_robots: int = 1,
        *,
        water: Water | None = None,
        dt: float = DEFAULT_DT,
        integrator: str = DEFAULT_INTEGRATOR,
        joint_damping: float = 0.0,
        joint_limits: JointLimits | None = None,
        motor_armature: float = 0.0,
        motor_time_constant: float = 0.0,
        initial_angles: ArrayLike | None = None,
        initial_velocities: ArrayLike | None = None,
    ) -> None:
        if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
            raise InputError(f"n_robots must be a whole number >= 1, got {n_robots!r}.")
        self.robot = robot
        self.dt = float(validation.positive("dt", dt, " s"))
        self._call, q0, v0 = simulate_inputs_for_torque(
            robot,
            n_robots,
            water=water,
            dt=self.dt,
            integrator=integrator,
            joint_damping=joint_damping,
            joint_limits=joint_limits,
            motor_armature=motor_armature,
            motor_time_constant=motor_time_constant,
            initial_angles=initial_angles,
            initial_velocities=initial_velocities,
        )
        self._activation = np.zeros((n_robots, robot.n_joints, 2))
        self._motors = np.zeros((n_robots, robot.n_joints, 4))
        self._motors[:, :, TORQUE_SWITCH] = np.inf
        out = self._call.run(q0, v0, self._activation, self._motors, 1, 1, False)
        self._motors[:, :, :] = 0.0  # the one step taken to record the start is not kept
        self.state = _state_at(out, 0, 0.0, self._motors)

    @property
    def n_robots(self) -> int:
        return self.state.ok.shape[0]

    def step(
        self,
        torques: ArrayLike,
        steps: int = 1,
        *,
        switch_at: ArrayLike | None = None,
        then: ArrayLike | None = None,
    ) -> PlantState:
        """Advance every robot by ``steps`` engine steps with the motors commanded to
        ``torques`` (N*m, > 0 increases the joint angle; (n_actuated,) or
        (P, n_actuated)). With ``switch_at`` (s, the plant's time, per joint) and ``then``
        (N*m), a joint's command becomes ``then`` from the step nearest its switch time on:
        the commands a bus delivers at different instants within one call. Returns (and
        keeps) the new state."""
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise InputError(f"steps must be a whole number >= 1, got {steps!r}.")
        s = self.state
        self._motors[:, :, TORQUE_CMD] = self._per_robot("joint torques", torques)
        if switch_at is None:
            self._motors[:, :, TORQUE_SWITCH] = np.inf
        else:
            at = self._per_robot("switch times", switch_at, allow_inf=True)
            self._motors[:, :, TORQUE_SWITCH] = at - s.time
            self._motors[:, :, TORQUE_NEXT] = self._per_robot("next torques", then)
        q0 = np.concatenate([s.head_pose, s.joint_angles], axis=1)
        v0 = np.concatenate([s.head_velocity, s.joint_velocities], axis=1)
        out = self._call.run(q0, v0, self._activation, self._motors, int(steps), int(steps), False)
        new = _state_at(out, -1, s.time + int(steps) * self.dt, self._motors)
        self.state = replace(new, ok=new.ok & s.ok)
        return self.state

    def _per_robot(self, name: str, values, allow_inf: bool = False) -> np.ndarray:
        na = self.robot.n_joints
        if values is None:
            raise InputError(f"{name} are needed with switch_at.")
        arr = np.atleast_2d(np.asarray(values, dtype=float))
        validation.finite(name, np.where(np.isposinf(arr), 0.0, arr) if allow_inf else arr)
        if arr.shape[-1] != na or arr.shape[0] not in (1, self.n_robots):
            raise InputError(
                f"{name} need {na} values per robot (for {self.n_robots} robots), "
                f"got shape {arr.shape}."
            )
        return np.broadcast_to(arr, (self.n_robots, na))


def _state_at(out: dict, k: int, time: float, motors: np.ndarray) -> PlantState:
    return PlantState(
        time=float(time),
        head_pose=out["base"][:, k].copy(),
        head_velocity=out["base_vel"][:, k].copy(),
        joint_angles=out["theta"][:, k].copy(),
        joint_velocities=out["thetad"][:, k].copy(),
        points=out["points"][:, k].copy(),
        commanded=motors[:, :, TORQUE_CMD].copy(),
        applied=motors[:, :, TORQUE_APPLIED].copy(),
        ok=out["ok"].copy(),
    )
