"""The EMG central pattern generator (thesis 6.4.1): coupled phase oscillators whose output
is the muscles' stimulation, with stretch feedback from the body.

A double chain of oscillators along the body, one per muscle: oscillator i = 2 j + s
drives joint j's left (s = 0) or right (s = 1) muscle, in the order of the stimulation's
(joint, side) axes. The equations are those of the salamander body CPG of Ijspeert,
Crespi, Ryczko and Cabelguen (Science 315:1416, 2007, supporting text, eqs. S1-S3), with
their drive saturation, and a stretch feedback added:

    dtheta_i/dt = 2 pi nu_i + sum_k r_k w_ik sin(theta_k - theta_i - phi_ik)
                  - sigma_j xi_i sin(theta_i)
    d2r_i/dt2   = a (a/4 (R_i + rho_j xi_i - r_i) - dr_i/dt)
    nu_i = c_nu1 d_i + c_nu0,  R_i = c_R1 d_i + c_R0   for d_low <= d_i <= d_high, else 0

theta in rad, r dimensionless (the burst's peak stimulation), nu in Hz, w in 1/s, a in
1/s, d the descending drive (dimensionless). The output of oscillator i is the burst law
of the reconstructed EMG (`salamuscle.model.emg.half_sine_burst_kernel`) taken at its
phase: u_i = min(max(r_i, 0), 1) sin(pi s_i / delta_j) while s_i = frac(theta_i / 2 pi) <
delta_j (joint j's duty cycle), else 0. A burst starts where theta_i crosses a multiple of
2 pi, so that oscillators locked at theta_i = 2 pi (f t - onset_i) fire exactly the
reconstructed EMG of those onsets; the default phase biases phi_ik = 2 pi (onset_i -
onset_k) make that state the chain's locked state.

The feedback (off by default, sigma = rho = 0): xi_i is the stretch of oscillator i's
muscle, the strain (l - d) / d of its muscle-tendon unit, l its length at the joint's
angle (`salamuscle.model.joint`) and d its length on the straight joint: > 0 stretched.
It is the body's bending as a stretch receptor in the muscle's place would sense it, the
same whatever the muscle's parameters, and what the robot measures with its encoders. The phase
term pulls a stretched muscle's oscillator towards its burst onset (theta = 0 mod 2 pi)
with rate sigma_j xi_i (rad/s): stretch excites the stretched side, as the lamprey's edge
cells excite the ipsilateral hemicord (Grillner et al., and the phase model of their
forcing, Massarelli et al. 2016, J. Math. Neurosci. 6:6); the amplitude term raises the
stretched side's burst by rho_j xi_i. Both are per joint. With a ``feedback_lead`` tau_j
(s, default 0) the sensed stretch is xi + tau_j dxi/dt, a receptor that also senses the
lengthening rate, as a muscle spindle's primary ending does: at frequency f its signal
leads the length by atan(2 pi f tau_j).

Turning: the left oscillators get the drive d + turning/2, the right d - turning/2, which
sets their burst amplitudes R_i; their frequency follows the mean drive d, so that the
sides stay in antiphase and the body turns towards the side with the larger drive (> 0
left, theta > 0 bends left). In the 2007 model the side's drive sets its frequency too;
with bursts for outputs that detuning shifts the sides off antiphase by asin(dw / 2 r w)
and the shift, not the amplitude, then steers: measured on the salamander robot, a
turning of +4 turned it right at -0.043 rad/s that way, and left at +0.065 rad/s with the
frequency on the mean drive (docs/model.md, "The CPG").

The scalar laws below are the one definition the engine's lanes, the robot's controller
and `integrate` (a scipy reference) all call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, TWO_PI, sin_cos_any
from salamuscle.model.emg import ReconstructedEMG, half_sine_burst_kernel
from salamuscle.model.joint import (
    length_rate,
    length_rate_kernel,
    muscle_lengths,
    muscle_lengths_kernel,
)
from salamuscle.model.morphology import Robot

# Ijspeert et al. 2007 (table S1): the body oscillators' coupling weight (1/s) between
# neighbours and across the body, and the amplitude's convergence rate a (1/s).
BODY_COUPLING = 10.0
CONTRALATERAL_COUPLING = 10.0
CONVERGENCE = 20.0


@dataclass(frozen=True)
class DriveMapping:
    """How the drive d sets an oscillator's intrinsic frequency nu = ``frequency_slope`` d
    + ``frequency_offset`` (Hz) and burst amplitude R = ``amplitude_slope`` d +
    ``amplitude_offset`` inside [``low``, ``high``]; outside, both are 0 (the oscillator
    stops: Ijspeert et al. 2007's saturation).

    The frequency law is the 2007 model's body oscillators' (table S1: 0.2 d + 0.3 Hz, from
    d = 1). Its amplitude law set joint angles; here R is the burst's peak stimulation, so
    the defaults are ours: R = 0.8 (the reconstructed EMG's `BURST_AMPLITUDE`) at the drive
    of 1 Hz (d = 3.5), rising with the drive to 1.0 at 2 Hz (thesis 2.3 leaves that room
    to strengthen the bursts with the frequency), and the upper bound d = 10 (2.3 Hz) where
    the 2007 model's body stops at 5 (1.3 Hz), so that the gait spans the axolotl's
    0.5-2 Hz (D'Aout and Aerts 1997). A burst above 1 is clipped to 1."""

    frequency_slope: float = 0.2
    frequency_offset: float = 0.3
    amplitude_slope: float = 0.04
    amplitude_offset: float = 0.66
    low: float = 1.0
    high: float = 10.0

    def __post_init__(self) -> None:
        for name in ("frequency_slope", "frequency_offset", "amplitude_slope", "amplitude_offset"):
            validation.finite(f"drive mapping {name}", getattr(self, name))
        validation.at_least("drive mapping low", self.low, 0.0)
        if not self.high > self.low:
            raise InputError(
                f"the drive mapping's high bound ({self.high:g}) must exceed its low "
                f"bound ({self.low:g})."
            )

    def frequency(self, drive: ArrayLike) -> np.ndarray:
        """Intrinsic frequency (Hz) at ``drive``."""
        d = np.asarray(drive, dtype=float)
        inside = (d >= self.low) & (d <= self.high)
        return np.where(inside, self.frequency_slope * d + self.frequency_offset, 0.0)

    def amplitude(self, drive: ArrayLike) -> np.ndarray:
        """Intrinsic burst amplitude (peak stimulation) at ``drive``."""
        d = np.asarray(drive, dtype=float)
        inside = (d >= self.low) & (d <= self.high)
        return np.where(inside, self.amplitude_slope * d + self.amplitude_offset, 0.0)

    def drive_for(self, frequency: float) -> float:
        """The drive whose intrinsic frequency is ``frequency`` (Hz), refused outside the
        drive's range."""
        f = float(validation.positive("CPG frequency", frequency, " Hz"))
        d = (f - self.frequency_offset) / self.frequency_slope
        if not self.low <= d <= self.high:
            top = self.frequency_slope * self.high + self.frequency_offset
            bottom = self.frequency_slope * self.low + self.frequency_offset
            raise InputError(
                f"the CPG's frequency must lie in [{bottom:g}, {top:g}] Hz (its drive in "
                f"[{self.low:g}, {self.high:g}]), got {f:g} Hz."
            )
        return d


@dataclass(frozen=True)
class CPG:
    """A CPG of ``n_joints`` = len(``duty``) joints, 2 n_joints oscillators (i = 2 j + s).

    ``weights`` (N, N, 1/s, >= 0) and ``phase_bias`` (N, N, rad): w_ik and phi_ik, the pull
    of oscillator k on i; ``duty`` (n_joints,) each joint's burst length (cycles, in (0,
    1)); ``drive`` (>= 0) and ``turning`` (the left-right drive difference); ``mapping``
    the drive's laws; ``convergence`` a (1/s); ``feedback_phase`` sigma_j (rad/s) and
    ``feedback_amplitude`` rho_j (per unit stretch) and ``feedback_lead`` tau_j (s, >= 0:
    the sensed stretch xi + tau dxi/dt), (n_joints,); ``initial_phase``
    (N,, rad) and ``initial_amplitude`` (N,) the state at t = 0 (its rate 0). Build one
    with `CPG.for_robot`."""

    weights: np.ndarray
    phase_bias: np.ndarray
    duty: np.ndarray
    drive: float
    initial_phase: np.ndarray
    initial_amplitude: np.ndarray
    turning: float = 0.0
    convergence: float = CONVERGENCE
    feedback_phase: np.ndarray | None = None
    feedback_amplitude: np.ndarray | None = None
    feedback_lead: np.ndarray | None = None
    mapping: DriveMapping = field(default_factory=DriveMapping)

    def __post_init__(self) -> None:
        duty = validation.in_open("CPG duty cycle", np.atleast_1d(self.duty), 0.0, 1.0)
        if duty.ndim != 1:
            raise InputError(f"the CPG's duty cycles must be one per joint, got {duty.shape}.")
        nj = duty.size
        n = 2 * nj
        values = {"duty": duty}
        for name in ("weights", "phase_bias"):
            m = validation.finite(f"the CPG's {name}", getattr(self, name))
            if m.shape != (n, n):
                raise InputError(
                    f"the CPG's {name} must be a {n} x {n} matrix (two oscillators per "
                    f"joint, {nj} joints), got shape {m.shape}."
                )
            values[name] = m
        validation.at_least("the CPG's coupling weights", values["weights"], 0.0, " 1/s")
        if np.any(np.diag(values["weights"]) != 0.0):
            raise InputError("the CPG's coupling weights must be 0 on the diagonal.")
        for name, unit in (("initial_phase", " rad"), ("initial_amplitude", "")):
            v = validation.finite(f"the CPG's {name}", getattr(self, name), unit)
            if v.shape != (n,):
                raise InputError(f"the CPG's {name} must hold {n} values, got shape {v.shape}.")
            values[name] = v
        validation.at_least("the CPG's drive", self.drive, 0.0)
        validation.finite("the CPG's turning", self.turning)
        validation.positive("the CPG's convergence", self.convergence, " 1/s")
        gains = (("feedback_phase", " rad/s"), ("feedback_amplitude", ""), ("feedback_lead", " s"))
        for name, unit in gains:
            raw = getattr(self, name)
            gain = validation.finite(f"the CPG's {name} gain", 0.0 if raw is None else raw, unit)
            if gain.ndim == 0:
                gain = np.full(nj, float(gain))
            if gain.shape != (nj,):
                raise InputError(
                    f"the CPG's {name} gain must be one value or {nj} (one per joint), "
                    f"got shape {gain.shape}."
                )
            values[name] = gain
        validation.at_least("the CPG's feedback lead", values["feedback_lead"], 0.0, " s")
        for name, value in values.items():
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        drives = self.drives
        if np.any(drives < 0):
            raise InputError(
                f"the CPG's drive minus half its turning must be >= 0, got "
                f"{self.drive:g} and turning {self.turning:g}."
            )

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        frequency: float = 1.0,
        *,
        emg_wave_speed: float | None = None,
        body_coupling: float = BODY_COUPLING,
        contralateral_coupling: float = CONTRALATERAL_COUPLING,
        **options,
    ) -> CPG:
        """The chain whose locked state fires `ReconstructedEMG.for_robot` (same duty cycles
        and onsets; its wave speed ``emg_wave_speed``) at ``frequency`` Hz: neighbours
        coupled both ways with ``body_coupling``, each joint's left and right with
        ``contralateral_coupling`` (1/s), started locked at the EMG's phases with the
        drive's amplitude. ``options`` go to `CPG` (``turning``, feedback gains,
        ``mapping``...)."""
        emg = ReconstructedEMG.for_robot(robot, emg_wave_speed, frequency=frequency)
        return cls.from_onsets(
            emg.onset_cycles,
            emg.duty_cycles,
            frequency,
            body_coupling=body_coupling,
            contralateral_coupling=contralateral_coupling,
            **options,
        )

    @classmethod
    def from_onsets(
        cls,
        onsets: ArrayLike,
        duty: ArrayLike,
        frequency: float,
        *,
        body_coupling: float = BODY_COUPLING,
        contralateral_coupling: float = CONTRALATERAL_COUPLING,
        **options,
    ) -> CPG:
        """The chain locked at burst ``onsets`` (n_joints, 2, cycles; left, right) with
        ``duty`` (n_joints,), at ``frequency`` (Hz) through the drive's mapping."""
        onset = validation.finite("CPG onsets", onsets, " cycles")
        if onset.ndim != 2 or onset.shape[1] != 2:
            raise InputError(f"CPG onsets must be (joints, 2), got shape {onset.shape}.")
        w_body = float(validation.at_least("body coupling", body_coupling, 0.0, " 1/s"))
        w_lr = float(
            validation.at_least("contralateral coupling", contralateral_coupling, 0.0, " 1/s")
        )
        nj = onset.shape[0]
        n = 2 * nj
        flat = onset.reshape(n)
        weights = np.zeros((n, n))
        for j in range(nj):
            for s in range(2):
                i = 2 * j + s
                weights[i, 2 * j + 1 - s] = w_lr
                if j > 0:
                    weights[i, i - 2] = w_body
                if j < nj - 1:
                    weights[i, i + 2] = w_body
        bias = TWO_PI * (flat[:, None] - flat[None, :])
        bias[weights == 0.0] = 0.0
        mapping = options.pop("mapping", DriveMapping())
        drive = mapping.drive_for(frequency)
        turning = float(options.get("turning", 0.0))
        amp = mapping.amplitude(_side_drives(nj, drive, turning))
        return cls(
            weights=weights,
            phase_bias=bias,
            duty=np.asarray(duty, dtype=float),
            drive=drive,
            initial_phase=-TWO_PI * flat,
            initial_amplitude=amp,
            mapping=mapping,
            **options,
        )

    @property
    def n_joints(self) -> int:
        return self.duty.size

    @property
    def n_oscillators(self) -> int:
        return 2 * self.duty.size

    @property
    def drives(self) -> np.ndarray:
        """Each oscillator's drive (N,): d + turning/2 on the left, d - turning/2 on the right."""
        return _side_drives(self.n_joints, self.drive, self.turning)

    @property
    def intrinsic_frequency(self) -> np.ndarray:
        """nu_i (Hz), (N,): the mean drive's, on both sides."""
        return np.full(self.n_oscillators, float(self.mapping.frequency(self.drive)))

    @property
    def intrinsic_amplitude(self) -> np.ndarray:
        """R_i, (N,)."""
        return self.mapping.amplitude(self.drives)

    @property
    def frequency(self) -> float:
        """The intrinsic frequency (Hz): the locked chain's without feedback."""
        return float(self.mapping.frequency(self.drive))

    def with_drive(self, drive: float, turning: float | None = None) -> CPG:
        """This CPG at another drive (and turning)."""
        return replace(self, drive=drive, turning=self.turning if turning is None else turning)

    def summary(self, frequency: float) -> dict:
        """What a swim's metrics.json and report say of this CPG: drive, turning, gains,
        intrinsic frequency and the ``frequency`` (Hz) it beat at."""
        return {
            "drive": self.drive,
            "turning": self.turning,
            "intrinsic_frequency_hz": self.frequency,
            "frequency_hz": float(frequency),
            "convergence_per_s": self.convergence,
            "feedback_phase_rad_s": self.feedback_phase.tolist(),
            "feedback_amplitude": self.feedback_amplitude.tolist(),
            "feedback_lead_s": self.feedback_lead.tolist(),
        }

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The couplings that are not zero: (E, 2) int (target i, source k) and (E, 2)
        float (w_ik, phi_ik)."""
        target, source = np.nonzero(self.weights)
        pairs = np.stack([target, source], axis=1).astype(np.int64)
        values = np.stack([self.weights[target, source], self.phase_bias[target, source]], axis=1)
        return pairs, values

    def node_table(self) -> np.ndarray:
        """Per oscillator (N, 5): 2 pi nu_i (rad/s), R_i, sigma_j, rho_j, tau_j (s) (what
        the engine and the robot load)."""
        return node_tables(self, [self.drive], [self.turning])[0]

    def initial_state(self) -> np.ndarray:
        """(N, 3): phase (rad), amplitude and its rate (1/s) at t = 0."""
        return np.column_stack(
            [self.initial_phase, self.initial_amplitude, np.zeros(self.n_oscillators)]
        )

    def stimulation(self, phase: ArrayLike, amplitude: ArrayLike, offset: float = 0.0):
        """The stimulation (..., n_joints, 2) of oscillators at ``phase`` (rad) and
        ``amplitude`` (..., N); ``offset`` (rad) delays every burst by that phase."""
        theta = np.asarray(phase, dtype=float)
        r = np.asarray(amplitude, dtype=float)
        duty = np.repeat(self.duty, 2)
        u = _bursts_of(
            theta.reshape(-1, self.n_oscillators),
            r.reshape(-1, self.n_oscillators),
            duty,
            float(offset),
        )
        return u.reshape(*theta.shape[:-1], self.n_joints, 2)


def node_tables(cpg: CPG, drive: ArrayLike, turning: ArrayLike) -> np.ndarray:
    """`CPG.node_table` of ``cpg`` at each of P drives and turnings (P,): (P, N, 5), for a
    batch whose copies are driven apart (a controller's actions)."""
    d = np.asarray(drive, dtype=float).reshape(-1, 1)
    t = np.asarray(turning, dtype=float).reshape(-1, 1)
    nodes = np.empty((d.shape[0], cpg.n_oscillators, 5))
    nodes[:, :, 0] = TWO_PI * cpg.mapping.frequency(d)
    nodes[:, :, 1] = cpg.mapping.amplitude(_side_drives(cpg.n_joints, d, t))
    nodes[:, :, 2] = np.repeat(cpg.feedback_phase, 2)
    nodes[:, :, 3] = np.repeat(cpg.feedback_amplitude, 2)
    nodes[:, :, 4] = np.repeat(cpg.feedback_lead, 2)
    return nodes


def _side_drives(n_joints: int, drive, turning) -> np.ndarray:
    """Each oscillator's drive, left d + turning/2, right d - turning/2: (N,) for scalars,
    (P, N) for (P, 1) columns."""
    return drive + np.tile([0.5, -0.5], n_joints) * turning


# The laws, once, as scalar kernels (inlined into the engine's loops over lanes).
_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}


@njit(**_KERNEL)
def coupling_kernel(theta_i, theta_k, r_k, w, phi):
    """Oscillator k's pull on i's phase rate (rad/s): r_k w_ik sin(theta_k - theta_i - phi_ik)."""
    return r_k * w * sin_cos_any(theta_k - theta_i - phi)[0]


@njit(**_KERNEL)
def phase_rate_kernel(theta, two_pi_nu, coupling, stretch, gain):
    """dtheta/dt (rad/s) from the intrinsic 2 pi nu, the summed coupling and the stretch
    feedback -sigma xi sin(theta)."""
    return two_pi_nu + coupling - gain * stretch * sin_cos_any(theta)[0]


@njit(**_KERNEL)
def amplitude_accel_kernel(r, r_dot, target, stretch, gain, a):
    """d2r/dt2 (1/s^2): a (a/4 (R + rho xi - r) - dr/dt)."""
    return a * (0.25 * a * (target + gain * stretch - r) - r_dot)


@njit(**_KERNEL)
def burst_kernel(theta, offset, duty, r):
    """The stimulation of an oscillator at phase ``theta`` (rad) and amplitude ``r``: the
    reconstructed EMG's half-sine burst, ``offset`` rad late, its peak r clipped to [0, 1]."""
    peak = min(max(r, 0.0), 1.0)
    return half_sine_burst_kernel((theta - offset) / TWO_PI, 1.0, 0.0, duty, peak)


@njit(**_KERNEL)
def stretch_kernel(tan_half, theta_dot, rest_length, r, lead):
    """The left muscle's sensed stretch xi + lead dxi/dt at tan(theta/2) and the joint's
    rate ``theta_dot`` (rad/s), xi = (l - d)/d (> 0 stretched); the right's is minus it."""
    l_left, _ = muscle_lengths_kernel(tan_half, rest_length, r)
    rate = -length_rate_kernel(tan_half, r) * theta_dot  # dl_left/dt, m/s
    return (l_left - rest_length + lead * rate) / rest_length


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def oscillator_rates(state, pairs, values, nodes, stretch, a, out):
    """The CPG's rates into ``out`` (N, 3: dtheta, dr, d2r) at ``state`` (N, 3: theta, r,
    dr) with the oscillators' ``stretch`` (N,); ``pairs``/``values`` from `CPG.edges`,
    ``nodes`` from `CPG.node_table`."""
    n = state.shape[0]
    coupling = np.zeros(n)
    for e in range(pairs.shape[0]):
        i, k = pairs[e, 0], pairs[e, 1]
        coupling[i] += coupling_kernel(
            state[i, 0], state[k, 0], state[k, 1], values[e, 0], values[e, 1]
        )
    for i in range(n):
        out[i, 0] = phase_rate_kernel(
            state[i, 0], nodes[i, 0], coupling[i], stretch[i], nodes[i, 2]
        )
        out[i, 1] = state[i, 2]
        out[i, 2] = amplitude_accel_kernel(
            state[i, 1], state[i, 2], nodes[i, 1], stretch[i], nodes[i, 3], a
        )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _bursts_of(theta, r, duty, offset):
    out = np.empty(theta.shape)
    for k in range(theta.shape[0]):
        for i in range(theta.shape[1]):
            out[k, i] = burst_kernel(theta[k, i], offset, duty[i], r[k, i])
    return out


def muscle_stretch(
    angles: ArrayLike,
    rest_length: ArrayLike,
    r: ArrayLike,
    rates: ArrayLike | None = None,
    lead: ArrayLike = 0.0,
) -> np.ndarray:
    """Sensed stretch (..., N) of each oscillator's muscle at joint ``angles`` (..., n_joints,
    rad) and ``rates`` (rad/s; None: 0) for joints of straight length ``rest_length`` (m),
    width ``r`` (m) and feedback ``lead`` (s), each (n_joints,): the feedback's xi + tau
    dxi/dt, xi = (l - d)/d."""
    theta = np.asarray(angles, dtype=float)
    d = np.asarray(rest_length, dtype=float)
    left, _ = muscle_lengths(theta, d, r)
    rate = 0.0 if rates is None else -length_rate(theta, r) * np.asarray(rates, dtype=float)
    xi_left = (left - d + np.asarray(lead, dtype=float) * rate) / d
    xi = np.stack([xi_left, -xi_left], axis=-1)
    return xi.reshape(*theta.shape[:-1], 2 * theta.shape[-1])


@dataclass(frozen=True)
class CPGRun:
    """A CPG integrated alone: ``time`` (T,) s, ``phase`` (T, N) rad, ``amplitude`` (T, N)
    and ``stimulation`` (T, n_joints, 2)."""

    time: np.ndarray
    phase: np.ndarray
    amplitude: np.ndarray
    stimulation: np.ndarray


def integrate(
    cpg: CPG,
    duration: float,
    dt: float = 1e-3,
    *,
    stretch=None,
    rtol: float = 1e-10,
    atol: float = 1e-10,
) -> CPGRun:
    """The CPG's equations integrated by scipy's `solve_ivp` (DOP853) for ``duration`` s,
    sampled every ``dt`` s, with ``stretch`` a function of time giving (N,) (None: no
    feedback): the reference the engine's integration is tested against, and the
    oscillators alone for plots."""
    duration = float(validation.positive("duration", duration, " s"))
    dt = float(validation.positive("dt", dt, " s"))
    pairs, values = cpg.edges()
    nodes = cpg.node_table()
    n = cpg.n_oscillators
    zero = np.zeros(n)
    out = np.empty((n, 3))

    def rhs(t, y):
        xi = zero if stretch is None else np.asarray(stretch(t), dtype=float)
        oscillator_rates(y.reshape(n, 3), pairs, values, nodes, xi, cpg.convergence, out)
        return out.reshape(-1).copy()

    time = np.arange(math.floor(duration / dt + 1e-9) + 1) * dt
    sol = solve_ivp(
        rhs,
        (0.0, time[-1]),
        cpg.initial_state().reshape(-1),
        method="DOP853",
        t_eval=time,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise InputError(f"the CPG's integration failed: {sol.message}")
    y = sol.y.T.reshape(time.size, n, 3)
    phase, amplitude = y[:, :, 0], y[:, :, 1]
    return CPGRun(time, phase, amplitude, cpg.stimulation(phase, amplitude))
