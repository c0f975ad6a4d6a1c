"""Target kinematics: the joint angles a fitted robot should swim with.

A target holds, per actuated joint, an amplitude A_j (rad) and the phase lag of joint j
behind joint j-1 (rad, none for the first joint), optionally their spread (standard
deviation) across animals. The desired angle is theta_j(t) = A_j sin(2 pi f t - Phi_j),
Phi_j the summed lags (MODEL.md section 5). The default is the thesis' table 2.1; a CSV of
the same columns (the tracking pipeline writes one) replaces it. A target may instead carry
a whole periodic waveform per joint (`salamuscle.analysis.target_from_trajectory`: the
kinematics of a simulated or recorded swim), for fits that must match more than a sine.

Table 2.1 describes the salamander robot's 8 joints. `target_for_robot` carries it to a
robot with other joints (the 30-segment model, a user's robot) by treating it as a body
wave, curvature amplitude and phase along the body (docs/fitting.md, "Targets for other
robots"); the fitting objective and the swim both call it, so they score one error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle import reference
from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.model.morphology import Robot
from salamuscle.model.wave import JointWave

CSV_COLUMNS = ("joint", "amplitude_rad", "phase_lag_rad")
CSV_SPREAD_COLUMNS = ("amplitude_sd_rad", "phase_lag_sd_rad")


@dataclass(frozen=True)
class Target:
    """Per-joint amplitude (rad), lag behind the previous joint (rad, NaN for joint 1), their
    spreads (rad, NaN where unknown) and the frequency (Hz) the lags refer to."""

    amplitude_rad: np.ndarray
    phase_lag_rad: np.ndarray
    amplitude_sd_rad: np.ndarray
    phase_lag_sd_rad: np.ndarray
    frequency: float = 1.0
    source: str = ""
    waveform: np.ndarray | None = None

    def __post_init__(self) -> None:
        amp = np.asarray(self.amplitude_rad, dtype=float)
        if amp.ndim != 1 or amp.size == 0:
            raise InputError("a target needs one amplitude per joint.")
        validation.positive("target amplitude", amp, " rad")
        lag = np.asarray(self.phase_lag_rad, dtype=float).copy()
        if lag.shape != amp.shape:
            raise InputError(
                f"a target needs one phase lag per joint ({amp.size}), got {lag.size}."
            )
        lag[0] = np.nan
        validation.finite("target phase lag", lag[1:], " rad")
        spreads = []
        for name, value in (
            ("amplitude spread", self.amplitude_sd_rad),
            ("phase lag spread", self.phase_lag_sd_rad),
        ):
            sd = np.broadcast_to(np.asarray(value, dtype=float), amp.shape).copy()
            known = sd[~np.isnan(sd)]
            validation.at_least(f"target {name}", known, 0.0, " rad")
            spreads.append(sd)
        validation.positive("target frequency", self.frequency, " Hz")
        if self.waveform is not None:
            wave = validation.finite("target waveform", self.waveform, " rad")
            if wave.ndim != 2 or wave.shape[1] != amp.size or wave.shape[0] < 4:
                raise InputError(
                    f"a target waveform needs (samples >= 4, {amp.size}) values, "
                    f"got shape {wave.shape}."
                )
            object.__setattr__(self, "waveform", wave.copy())
        object.__setattr__(self, "amplitude_rad", amp.copy())
        object.__setattr__(self, "phase_lag_rad", lag)
        object.__setattr__(self, "amplitude_sd_rad", spreads[0])
        object.__setattr__(self, "phase_lag_sd_rad", spreads[1])

    @property
    def n_joints(self) -> int:
        return self.amplitude_rad.size

    @property
    def cumulative_phase_rad(self) -> np.ndarray:
        """Phase Phi_j of each joint behind joint 1 (rad): the summed lags, 0 for joint 1."""
        return np.concatenate([[0.0], np.cumsum(self.phase_lag_rad[1:])])

    def desired_angles(self, time: np.ndarray, frequency: float | None = None) -> np.ndarray:
        """theta_j(t) = A_j sin(2 pi f t - Phi_j) (rad), shape (len(time), n_joints); ``f``
        defaults to the target's frequency. Lags stay in rad at any frequency, as the thesis
        rescaled its data to 1 Hz by keeping phases and amplitudes. A target with a
        ``waveform`` (one cycle, sample k of K at phase k/K) repeats it instead."""
        f = self.frequency if frequency is None else frequency
        time = np.asarray(time, dtype=float)
        if self.waveform is not None:
            k = self.waveform.shape[0]
            grid = np.arange(k) / k
            phase = np.mod(f * time, 1.0)
            columns = [
                np.interp(phase, grid, self.waveform[:, j], period=1.0)
                for j in range(self.n_joints)
            ]
            return np.stack(columns, axis=1)
        return self.joint_wave(f).angles(time)

    def joint_wave(self, frequency: float | None = None) -> JointWave:
        """The target's sine wave A_j sin(2 pi f t - Phi_j) at ``frequency`` (Hz; default
        the target's own), e.g. to impose it on a robot (``simulate(mode="prescribed")``)."""
        f = self.frequency if frequency is None else frequency
        return JointWave(self.amplitude_rad, self.cumulative_phase_rad, f)


def thesis_target(amplitude: str = "max") -> Target:
    """The median salamander kinematics of thesis table 2.1 at 1 Hz; ``amplitude`` picks
    the (max-min)/2 row (``"max"``, the thesis' choice) or the sine-fit row."""
    table = reference.target_kinematics()
    rows = {"max": table.amplitude_max_rad, "sinefit": table.amplitude_sinefit_rad}
    if amplitude not in rows:
        raise InputError(f"amplitude must be 'max' or 'sinefit', got {amplitude!r}.")
    unknown = np.full(table.joint.size, np.nan)
    return Target(rows[amplitude], table.phase_lag_rad, unknown, unknown, 1.0, table.source)


def joint_spans_bl(robot: Robot) -> np.ndarray:
    """The stretch of body each actuated joint bends (BL): from the middle of the module in
    front of it to the middle of the module behind it. A joint angle is the difference of
    the two modules' headings, and a module's heading is that of the body curve at its
    middle, so the angle is the curvature integrated over this stretch. (Not
    `Robot.segment_lengths`, the muscle rest length, which is the module behind alone; the
    two agree wherever neighbouring modules are equally long, as in every preset.)"""
    lengths = np.array([m.length for m in robot.modules])
    return 0.5 * (lengths[:-1] + lengths[1:]) / robot.reference_length


def target_for_robot(
    robot: Robot, target: Target | None = None, source: Robot | None = None
) -> Target:
    """The target ``robot`` is scored against (default target: thesis table 2.1): ``target``
    itself where it has one entry per joint of ``robot``, otherwise ``target`` read as the
    body wave of the ``source`` robot (default: the salamander robot, whose 8 joints table
    2.1 describes) and carried to ``robot``'s joints by `carry_along_body`. The fitting
    objective and `salamuscle.swim.prepare_swim` both call it, so fit and swim score one
    error. A target that cannot be carried over is refused in one sentence."""
    target = thesis_target() if target is None else target
    if target.n_joints == robot.n_joints:
        return target
    return carry_along_body(target, morphology.salamander() if source is None else source, robot)


def carry_along_body(target: Target, source: Robot, robot: Robot) -> Target:
    """``target``, a sine target of the ``source`` robot's joints, as a body wave carried to
    the joints of ``robot`` (docs/fitting.md, "Targets for other robots").

    At each source joint, at s_j (BL behind the snout) bending a span d_j (BL,
    `joint_spans_bl`), the curvature amplitude is kappa_j = A_j / d_j (rad/BL) and the
    phase Phi_j the summed lags (rad, as given: not wrapped). At a joint of ``robot`` at
    s'_k with span d'_k:

        A'_k = kappa(s'_k) d'_k,   Phi'_k = Phi(s'_k),   lag'_k = Phi'_k - Phi'_{k-1},

    kappa and Phi linear in s between the source joints; in front of the first and behind
    the last, kappa is held at its end value and Phi goes on along its end slope (the end
    joints' lag per BL). At the source's own joints the rule gives the target back, and a
    robot with finer joints gets the same wave (the same phase per BL, so the same wave
    speed in BL per cycle) with amplitudes in proportion to its spans. The derived target
    keeps the frequency; its spreads are unknown (NaN).

    Refused in one sentence: a target with a whole waveform per joint (a recorded swim's
    joints are not samples of one travelling sine along the body), and a target whose
    joint count is not the source's."""
    if target.waveform is not None:
        raise InputError(
            f"a target with a whole waveform for {target.n_joints} joints cannot be carried "
            f"to robot {robot.name!r}'s {robot.n_joints} joints; give a target with "
            f"{robot.n_joints} joints."
        )
    if target.n_joints != source.n_joints:
        raise InputError(
            f"a target of {target.n_joints} joints cannot be derived for robot "
            f"{robot.name!r} ({robot.n_joints} joints): give one of {robot.n_joints} joints, "
            f"or one of {source.n_joints} (the {source.name} robot's joints, carried along "
            "the body)."
        )
    s, s_new = source.joint_positions_bl, robot.joint_positions_bl
    curvature = target.amplitude_rad / joint_spans_bl(source)  # rad/BL
    phase = target.cumulative_phase_rad
    # np.interp holds both ends, which is the rule for the curvature; the phase is then
    # continued along the end slopes, so the wave keeps its end speed beyond the last known
    # joint instead of standing still there.
    new_phase = np.interp(s_new, s, phase)
    if s.size > 1:
        front, back = s_new < s[0], s_new > s[-1]
        slope_front = (phase[1] - phase[0]) / (s[1] - s[0])  # rad/BL
        slope_back = (phase[-1] - phase[-2]) / (s[-1] - s[-2])
        new_phase[front] = phase[0] + slope_front * (s_new[front] - s[0])
        new_phase[back] = phase[-1] + slope_back * (s_new[back] - s[-1])
    amplitude = np.interp(s_new, s, curvature) * joint_spans_bl(robot)
    lag = np.concatenate([[np.nan], np.diff(new_phase)])
    unknown = np.full(robot.n_joints, np.nan)
    return Target(
        amplitude,
        lag,
        unknown,
        unknown,
        target.frequency,
        f"{target.source}, carried along the body from the {source.name} robot's "
        f"{source.n_joints} joints to robot {robot.name}'s {robot.n_joints}",
    )


def target_from_csv(path: str | Path, frequency: float = 1.0) -> Target:
    """A target from a CSV with columns ``joint, amplitude_rad, phase_lag_rad`` and
    optionally ``amplitude_sd_rad, phase_lag_sd_rad``; the first joint's lag may be empty.
    Lines starting with ``#`` are comments (a ``# source:`` line names the data)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise InputError(f"cannot read the target file {path}: {exc.strerror}.") from None
    source = next(
        (ln.removeprefix("# source:").strip() for ln in lines if ln.startswith("# source:")),
        str(path),
    )
    rows = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    if not rows:
        raise InputError(f"the target file {path} has no header line.")
    header = [h.strip() for h in rows[0].split(",")]
    validation.header_columns(f"the target file {path}", header, CSV_COLUMNS, CSV_SPREAD_COLUMNS)
    columns: dict[str, list[float]] = {c: [] for c in header}
    for number, line in enumerate(rows[1:], start=2):
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(header):
            raise InputError(
                f"line {number} of {path} has {len(cells)} cells, the header {len(header)}."
            )
        for name, cell in zip(header, cells, strict=True):
            try:
                columns[name].append(float(cell) if cell else np.nan)
            except ValueError:
                raise InputError(
                    f"line {number} of {path}: {name} is {cell!r}, not a number."
                ) from None
    joint = np.array(columns["joint"])
    if joint.size == 0 or not np.array_equal(joint, np.arange(1, joint.size + 1)):
        raise InputError(f"the joints of {path} must be numbered 1, 2, ... in order.")
    nan = np.full(joint.size, np.nan)
    return Target(
        np.array(columns["amplitude_rad"]),
        np.array(columns["phase_lag_rad"]),
        np.array(columns.get("amplitude_sd_rad", nan)),
        np.array(columns.get("phase_lag_sd_rad", nan)),
        frequency,
        source,
    )


def write_target_csv(target: Target, path: str | Path) -> Path:
    """Write ``target`` in the format `target_from_csv` reads."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def cell(v: float) -> str:
        return "" if np.isnan(v) else f"{v:.6g}"

    lines = [f"# source: {target.source}", ",".join(CSV_COLUMNS + CSV_SPREAD_COLUMNS)]
    for j in range(target.n_joints):
        values = (
            target.amplitude_rad[j],
            target.phase_lag_rad[j],
            target.amplitude_sd_rad[j],
            target.phase_lag_sd_rad[j],
        )
        lines.append(",".join([str(j + 1), *map(cell, values)]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
