"""The joint wave theta_j(t) = A_j sin(2 pi f t - Phi_j): amplitudes A_j (rad), phases Phi_j
(rad, growing towards the tail for a wave running from head to tail), frequency f (Hz).

It is the target kinematics (MODEL.md section 5), the motion the prescribed mode imposes
and what the PD mode tracks. The equation is written once, in `joint_wave_kernel`, which
the engine inlines in its loops over SIMD lanes and `JointWave` evaluates for arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from salamuscle.base import validation, vecmath


@njit(cache=True, fastmath=vecmath.FASTMATH, error_model=vecmath.ERROR_MODEL, inline="always")
def joint_wave_kernel(amplitude, phase, two_pi_f, t):
    """Angle (rad), rate (rad/s) and acceleration (rad/s^2) of A sin(2 pi f t - Phi) at t (s)."""
    s, c = vecmath.sin_cos_any(two_pi_f * t - phase)
    return amplitude * s, amplitude * two_pi_f * c, -amplitude * two_pi_f * two_pi_f * s


@njit(cache=True)
def _wave_series(amplitude, phase, two_pi_f, time):
    """Angles and rates (T, P, n) of the waves (P, n) at the times (T,)."""
    angle = np.empty((time.size, *amplitude.shape))
    rate = np.empty_like(angle)
    for k in range(time.size):
        for p in range(amplitude.shape[0]):
            for j in range(amplitude.shape[1]):
                angle[k, p, j], rate[k, p, j], _ = joint_wave_kernel(
                    amplitude[p, j], phase[p, j], two_pi_f, time[k]
                )
    return angle, rate


@dataclass(frozen=True)
class JointWave:
    """Joint angles theta_j(t) = A_j sin(2 pi f t - Phi_j): amplitudes (rad) and phases (rad),
    shape (n_joints,) or (P, n_joints), and a frequency (Hz). Drives the prescribed and PD
    modes of `salamuscle.simulate`; a `salamuscle.Target` is one too."""

    amplitude: np.ndarray
    phase: np.ndarray
    frequency: float = 1.0

    def __post_init__(self) -> None:
        amp = np.atleast_2d(validation.finite("wave amplitude", self.amplitude, " rad"))
        phase = np.atleast_2d(validation.finite("wave phase", self.phase, " rad"))
        amp, phase = np.broadcast_arrays(amp, phase)
        validation.positive("wave frequency", self.frequency, " Hz")
        object.__setattr__(self, "amplitude", np.ascontiguousarray(amp, dtype=float))
        object.__setattr__(self, "phase", np.ascontiguousarray(phase, dtype=float))

    @classmethod
    def travelling(
        cls, amplitude: ArrayLike, lag_per_joint: float, frequency: float = 1.0
    ) -> JointWave:
        """A wave whose phase grows by ``lag_per_joint`` rad from each joint to the next."""
        amp = np.asarray(amplitude, dtype=float)
        return cls(amp, lag_per_joint * np.arange(amp.shape[-1]), frequency)

    @property
    def n_joints(self) -> int:
        return self.amplitude.shape[-1]

    def angles_and_rates(self, time: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """theta_j (rad) and dtheta_j/dt (rad/s) at ``time`` (s): for a scalar time each
        (sets, n_joints), for an array of T times each (T, sets, n_joints)."""
        t = np.asarray(validation.finite("time", time, " s"), dtype=float)
        angle, rate = _wave_series(
            self.amplitude, self.phase, 2 * math.pi * self.frequency, np.atleast_1d(t).ravel()
        )
        return (angle[0], rate[0]) if t.ndim == 0 else (angle, rate)

    def angles(self, time: ArrayLike) -> np.ndarray:
        """theta_j (rad) of the first set at the times (s) of ``time``: (T, n_joints)."""
        return self.angles_and_rates(np.atleast_1d(time))[0][:, 0]
