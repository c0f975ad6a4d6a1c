"""What one control period of the swimmers yields, compiled: the actions' check, the state
taken from the engine's last record, the rewards and terminations, and the observations.

These run once per environment step on arrays of a few thousand numbers; as numpy
expressions they were some twenty array operations of a few microseconds each, 15 % of a
256-copy step beside the engine call (`benchmarks/gym_throughput.py`). `salamuscle.envs.swimmer`
documents the quantities; units: m, rad, s, W, BL/s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def first_outside(actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[int, int]:
    """(copy, component) of the first action outside [low, high] or not finite, in row
    order; (-1, -1) when all are inside."""
    n, m = actions.shape
    for i in range(n):
        for k in range(m):
            a = actions[i, k]
            if not (low[k] <= a <= high[k]):  # NaN fails both
                return i, k
    return -1, -1


@njit(cache=True)
def take_state(
    base: np.ndarray,
    base_vel: np.ndarray,
    theta: np.ndarray,
    thetad: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
) -> None:
    """The generalised positions ``q`` and velocities ``v`` (n, 3 + n_joints; the head's
    x, y, heading, then the joint angles) set, in place, from the engine's last record."""
    n, last = base.shape[0], base.shape[1] - 1
    nj = theta.shape[2]
    for i in range(n):
        for k in range(3):
            q[i, k] = base[i, last, k]
            v[i, k] = base_vel[i, last, k]
        for j in range(nj):
            q[i, 3 + j] = theta[i, last, j]
            v[i, 3 + j] = thetad[i, last, j]


@njit(cache=True)
def period_outcome(
    q: np.ndarray,
    x_before: np.ndarray,
    energy: np.ndarray,
    engine_ok: np.ndarray,
    stop_time: np.ndarray,
    stop_run: np.ndarray,
    period: float,
    dt: float,
    stop_hold: float,
    body_length: float,
    mass: float,
    energy_weight: float,
    rewards: np.ndarray,
    terminated: np.ndarray,
    speed: np.ndarray,
    power: np.ndarray,
    held_stop: np.ndarray,
) -> None:
    """Each copy's reward (speed in BL/s minus ``energy_weight`` times its metabolic power
    per mass, W/kg), termination, speed, power (W) and whether a stop was held, in place,
    from its state ``q`` after the period and its head's x before it. ``stop_run`` (s, per
    joint: how long it has stayed beyond its stop) grows by the period where the joint
    stayed there for the whole period (``stop_time``), else restarts at 0. A copy whose
    engine run failed or whose state is not finite is terminated with reward, speed and
    power 0: its numbers are never returned as fresh ones."""
    n, nj = stop_time.shape
    for i in range(n):
        held = False
        for j in range(nj):
            whole = stop_time[i, j] >= period - 0.5 * dt
            stop_run[i, j] = stop_run[i, j] + period if whole else 0.0
            held = held or stop_run[i, j] >= stop_hold - 0.5 * dt
        finite = engine_ok[i]
        for k in range(q.shape[1]):
            finite = finite and math.isfinite(q[i, k])
        total = 0.0
        for j in range(energy.shape[1]):
            for s in range(energy.shape[2]):
                total += energy[i, j, s]
        p = total / period
        u = (q[i, 0] - x_before[i]) / period / body_length
        held_stop[i] = held
        terminated[i] = held or not finite
        rewards[i] = u - energy_weight * p / mass if finite else 0.0
        speed[i] = u if finite else 0.0
        power[i] = p if finite else 0.0


@njit(cache=True)
def observe(
    q: np.ndarray,
    v: np.ndarray,
    n_joints: int,
    body_length: float,
    stretch: np.ndarray,
    obs: np.ndarray,
) -> None:
    """The observations (n, size), in place: the joint angles and rates, the head's
    forward and lateral velocity in its own frame (BL/s), its heading rate, the cosine and
    sine of its heading, then ``stretch`` (n, k; k = 0 for none). A number that is not
    finite reads 0."""
    n = q.shape[0]
    for i in range(n):
        heading = q[i, 2]
        c, s = math.cos(heading), math.sin(heading)
        vx, vy = v[i, 0], v[i, 1]
        for j in range(n_joints):
            obs[i, j] = q[i, 3 + j]
            obs[i, n_joints + j] = v[i, 3 + j]
        at = 2 * n_joints
        obs[i, at] = (c * vx + s * vy) / body_length
        obs[i, at + 1] = (-s * vx + c * vy) / body_length
        obs[i, at + 2] = v[i, 2]
        obs[i, at + 3] = c
        obs[i, at + 4] = s
        for k in range(stretch.shape[1]):
            obs[i, at + 5 + k] = stretch[i, k]
        for k in range(obs.shape[1]):
            if not math.isfinite(obs[i, k]):
                obs[i, k] = 0.0
