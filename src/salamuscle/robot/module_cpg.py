"""A joint module's share of the CPG (thesis 6.4 and 6.6): its joint's two oscillators,
integrated in the module with the engine's rates (`salamuscle.model.cpg.oscillator_rates`)
and coupled to its neighbours' oscillators through the frames they put on the bus. The
reference a firmware port follows, and what the emulated modules run.

- The head broadcasts the CPG's drive and turning once a period
  (`salamuscle.robot.codec.Codec.drive_broadcast`); the module takes its oscillators'
  intrinsic frequency and amplitude from them (`salamuscle.model.cpg.node_tables`).
- Every few ms each module sends its two oscillators' phases and amplitudes
  (`salamuscle.robot.codec.Codec.oscillator_state`). A module keeps the last state heard
  of each oscillator coupled into its own and, until the next frame, advances that
  neighbour at its intrinsic frequency, amplitude held: the neighbour's own equation
  without the coupling and feedback it alone knows. The frame's bus time is not corrected
  for (0.1-0.5 ms, 1e-3 rad at 1 Hz).
- Before its first frame a neighbour is taken at the CPG's initial state from the first
  broadcast (every module holds the whole CPG, initial state included): the chain starts
  locked, as the engine's does.
- A neighbour not heard of for ``silence_s`` is left out of the coupling: the module beats on
  at its own frequency, and the chain splits there rather than follow a frozen phase.
- The stretch feedback is the module's own: its joint's angle and velocity.

Only neighbours may couple: a CPG whose couplings reach past the next joint is refused (the
frames go to every node, but the module keeps only its neighbours', as a firmware with a
few slots would). Units: phases rad inside (cycles on the bus), times s, rates rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.base.vecmath import TWO_PI
from salamuscle.model.cpg import (
    CPG,
    burst_kernel,
    node_tables,
    oscillator_rates,
    stretch_kernel,
)
from salamuscle.robot.drive import CPG_STEP


def check_neighbour_couplings(cpg: CPG) -> None:
    """Refuse, in one sentence, a CPG the modules cannot run over the bus: one that couples
    an oscillator to one more than a joint away."""
    pairs, _ = cpg.edges()
    far = np.abs(pairs[:, 0] // 2 - pairs[:, 1] // 2) > 1
    if far.any():
        i, k = pairs[np.argmax(far)]
        raise InputError(
            f"the modules couple their oscillators only with their neighbours' over the bus; "
            f"this CPG couples oscillator {k} (joint {k // 2 + 1}) into oscillator {i} "
            f"(joint {i // 2 + 1}): run --architecture head."
        )


class ModuleOscillators:
    """Joint ``joint``'s (0-based) oscillators 2 joint (left) and 2 joint + 1 (right) of
    ``cpg``, for a joint of straight length ``rest_length`` (m) and width ``r`` (m), with
    the parameter set's ``time_lag`` (s) applied to the bursts as the phase 2 pi nu lag."""

    def __init__(self, cpg: CPG, joint: int, rest_length: float, r: float, time_lag: float) -> None:
        check_neighbour_couplings(cpg)
        own = (2 * joint, 2 * joint + 1)
        pairs, values = cpg.edges()
        into = np.isin(pairs[:, 0], own)
        neighbours = sorted(set(pairs[into, 1].tolist()) - set(own))
        self.slots = np.array([*own, *neighbours], dtype=np.int64)  # the CPG's indices
        local = {int(g): i for i, g in enumerate(self.slots)}
        self._slot_of = {g: i for g, i in local.items() if i >= 2}  # neighbours' slots
        self.pairs = np.array(
            [[local[int(i)], local[int(k)]] for i, k in pairs[into]], dtype=np.int64
        ).reshape(-1, 2)
        self._values = values[into].copy()
        self.values = self._values.copy()
        self.cpg, self.joint = cpg, joint
        self.rest, self.r, self.lag = float(rest_length), float(r), float(time_lag)
        self.duty = float(cpg.duty[joint])
        self.state = cpg.initial_state()[self.slots]
        self.time: float | None = None  # local time of the state; None: not started
        self.started: float | None = None  # local time of the first broadcast
        # Each neighbour slot's last heard phase (rad), amplitude and when (local s).
        m = self.slots.size
        self._heard = self.state[:, :2].copy()
        self._heard_at = np.full(m, np.nan)
        self._f = np.empty((m, 3))
        self._g = np.empty((m, 3))
        self._xi = np.zeros(m)
        self._lead = float(cpg.feedback_lead[joint])
        self.set_drive(cpg.drive, cpg.turning)

    @property
    def neighbours(self) -> np.ndarray:
        """The CPG indices of the neighbours' oscillators coupled into this module's."""
        return self.slots[2:]

    def set_drive(self, drive: float, turning: float) -> None:
        """The head's broadcast drive and turning: the oscillators' intrinsic frequency and
        amplitude (and the lag's phase, which follows the frequency)."""
        self.nodes = node_tables(self.cpg, [drive], [turning])[0][self.slots]
        self.offset = self.nodes[:2, 0] * self.lag

    def start(self, time: float) -> None:
        """The first broadcast came at local ``time`` (s): the oscillators start from the
        CPG's initial state, and so do the neighbours as this module sees them."""
        if self.time is None:
            self.time = self.started = float(time)
            self._heard_at[2:] = self.time

    def on_state(self, time: float, joint: int, phase_cycles, amplitude) -> None:
        """A neighbour's frame at local ``time``: joint ``joint``'s two oscillators at
        ``phase_cycles`` (cycles) and ``amplitude`` (left, right). Frames of joints that do
        not couple into this module's are ignored."""
        for side in range(2):
            slot = self._slot_of.get(2 * joint + side)
            if slot is not None:
                self._heard[slot] = (TWO_PI * float(phase_cycles[side]), float(amplitude[side]))
                self._heard_at[slot] = float(time)

    def advance(self, time: float, angle: float, velocity: float, silence_s: float) -> None:
        """The module's oscillators from their last time to local ``time`` (s), in Heun steps
        of at most `salamuscle.robot.drive.CPG_STEP`, with the stretch of the joint's
        ``angle`` (rad) and ``velocity`` (rad/s) held over them; neighbours silent for
        longer than ``silence_s`` (s) are left out of the coupling."""
        if self.time is None or time <= self.time:
            return
        # The engine's stretch law (`salamuscle.model.cpg.stretch_kernel`), the right side's
        # minus the left's; the neighbours' slots take none (their rates are not used).
        tan_half = math.tan(0.5 * min(max(angle, -3.0), 3.0))
        left = stretch_kernel(tan_half, velocity, self.rest, self.r, self._lead)
        xi = self._xi
        xi[0], xi[1] = left, -left
        live = np.ones(self.slots.size, dtype=bool)
        live[2:] = time - self._heard_at[2:] <= silence_s
        self.values[:, 0] = self._values[:, 0] * live[self.pairs[:, 1]]
        span = time - self.time
        steps = max(1, math.ceil(span / CPG_STEP - 1e-9))
        h = span / steps
        a = self.cpg.convergence
        t = self.time
        for _ in range(steps):
            self._place_neighbours(t)
            oscillator_rates(self.state, self.pairs, self.values, self.nodes, xi, a, self._f)
            predicted = self.state + h * self._f
            self._place_neighbours(t + h, predicted)
            oscillator_rates(predicted, self.pairs, self.values, self.nodes, xi, a, self._g)
            self.state[:2] += 0.5 * h * (self._f[:2] + self._g[:2])
            t += h
        self.time = float(time)
        self._place_neighbours(self.time)

    def _place_neighbours(self, t: float, state: np.ndarray | None = None) -> None:
        """The neighbours' slots of ``state`` (default: the module's) at local time ``t``:
        their last heard phase advanced at their intrinsic frequency, amplitude held."""
        state = self.state if state is None else state
        since = t - self._heard_at[2:]  # set for every slot from the start on
        state[2:, 0] = self._heard[2:, 0] + self.nodes[2:, 0] * since
        state[2:, 1] = self._heard[2:, 1]
        state[2:, 2] = 0.0

    def stimulation(self) -> np.ndarray:
        """The bursts (2,: left, right) of the module's two oscillators now."""
        return np.array(
            [
                burst_kernel(self.state[s, 0], self.offset[s], self.duty, self.state[s, 1])
                for s in range(2)
            ]
        )

    def frame_values(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """What the module's oscillator frame carries: the phases (cycles) and amplitudes of
        its left and right oscillators."""
        phase = self.state[:2, 0] / TWO_PI
        amplitude = self.state[:2, 1]
        return (float(phase[0]), float(phase[1])), (float(amplitude[0]), float(amplitude[1]))
