"""The controller's safety functions: a torque clamp per joint, a joint-angle guard, and a
watchdog over silent modules. Each decision is returned with its reason so the cycle log
can say when and why; zero torques on every exit are the controller's (`controller.py`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.robot import defaults


@dataclass(frozen=True)
class SafetySettings:
    """``torque_limit`` (N*m, one for every joint or one per joint): no command beyond it is
    sent. ``angle_guard`` (rad): a joint measured beyond +-guard gets no torque that would
    bend it further. ``silent_cycles``: a module that has not answered for that many cycles
    in a row gets zero torque until it answers again; ``max_silent``: with more silent
    modules than that, every torque goes to zero and the run stops."""

    torque_limit: float | tuple[float, ...] = defaults.TORQUE_LIMIT_NM
    angle_guard: float = defaults.ANGLE_GUARD_RAD
    silent_cycles: int = 3
    max_silent: int = 2

    def __post_init__(self) -> None:
        validation.positive("torque limit", self.torque_limit, " N*m")
        validation.in_open("angle guard", self.angle_guard, 0.0, np.pi, " rad")
        for name in ("silent_cycles", "max_silent"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InputError(f"{name} must be a whole number >= 0, got {value!r}.")
        if self.silent_cycles < 1:
            raise InputError(f"silent_cycles must be at least 1, got {self.silent_cycles}.")

    def limits(self, n_joints: int) -> np.ndarray:
        """The torque limit of each of ``n_joints`` joints (N*m)."""
        limit = np.atleast_1d(np.asarray(self.torque_limit, dtype=float))
        if limit.size not in (1, n_joints):
            raise InputError(
                f"torque_limit needs 1 or {n_joints} values (one per joint), got {limit.size}."
            )
        return np.broadcast_to(limit, (n_joints,)).copy()


def clamp_torques(torque: ArrayLike, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(torques clipped to +-``limit``, mask of the joints that were clipped); a torque that
    is not finite becomes zero (and counts as clipped)."""
    tau = np.asarray(torque, dtype=float)
    bad = ~np.isfinite(tau)
    clipped = np.clip(np.where(bad, 0.0, tau), -limit, limit)
    return clipped, bad | (np.abs(tau) > limit)


def guard_angles(
    torque: np.ndarray, theta: np.ndarray, guard: float
) -> tuple[np.ndarray, np.ndarray]:
    """(torques, mask of guarded joints): a joint beyond +-``guard`` keeps only a torque
    that brings it back (sign opposite to its angle)."""
    beyond = np.abs(theta) > guard
    further = beyond & (np.sign(torque) == np.sign(theta))
    return np.where(further, 0.0, torque), further


class Watchdog:
    """Counts, per module, the cycles in a row without an answer."""

    def __init__(self, n_modules: int, settings: SafetySettings) -> None:
        self.settings = settings
        self.silent_for = np.zeros(n_modules, dtype=int)

    def update(self, answered: np.ndarray) -> tuple[np.ndarray, str | None]:
        """Note which modules answered this cycle; returns (mask of the modules to give
        zero torque, the reason to stop the run or None)."""
        self.silent_for = np.where(answered, 0, self.silent_for + 1)
        silent = self.silent_for >= self.settings.silent_cycles
        if silent.sum() > self.settings.max_silent:
            names = ", ".join(str(i + 1) for i in np.flatnonzero(silent))
            return silent, (
                f"{silent.sum()} modules (joints {names}) silent for "
                f"{self.settings.silent_cycles} cycles or more, more than the "
                f"{self.settings.max_silent} allowed: all torques to zero, run stopped"
            )
        return silent, None
