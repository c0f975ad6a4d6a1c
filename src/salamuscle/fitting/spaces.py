"""Parameter spaces (thesis 4.4, MODEL.md section 6): which muscle parameters a fit opens,
their ranges, and the map between the optimisers' unit box [0, 1]^D and physical values.

Two kinds of space:

- ``per-joint``: F_max, l_opt and r of every joint are open (Full, Full-restrain);
- ``profile``: l_opt of every joint, plus one F_max and one r that the weight and width
  profiles (thesis tables 4.3-4.4) scale joint by joint (Profile).

A space may also open the extensions of thesis 6.3, each per joint in a per-joint space and
one value along the body in a profile space: the joints' parallel tissue (fig. 6.2), a
spring and a damper, scaled along the body by the weight profile (suffix ``+tissue``), and
the muscles' tendon ratio (`salamuscle.model.tendon`, the same everywhere along the body; suffix
``+tendon``), and the share of fast fibres in two fibre populations (thesis 6.3.1, the
same everywhere; suffix ``+fibres``). Suffixes combine: ``full+tissue+tendon``. Suffix
``+cpg`` drives the muscles with the CPG (`salamuscle.model.cpg`) instead of the
reconstructed EMG and opens its stretch-feedback gains (one phase and one amplitude gain
for every joint) and the wave speed its phase biases are set by: each set swims its own
CPG. Every space ends with the TimeLag dimension, the stimulation delay in [0, 1/f).

The thesis' ranges are for the salamander robot (segments of 0.095 m, BL 1.105 m). For
other robots they scale: l_opt by each joint's segment length (0.095 m -> d_j), r by the
body length (0.0633 BL x 2, the widest half-width times two), F_max stays 0-200 N, and the
profiles are interpolated at the robot's joint positions (BL) from the salamander robot's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from salamuscle import reference
from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.model.cpg import DriveMapping
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import TISSUE_DAMPING_MAX, TISSUE_STIFFNESS_MAX, MuscleParameters
from salamuscle.model.tendon import TENDON_RATIO_MAX, TENDON_RATIO_MIN

F_MAX_RANGE = (0.0, 200.0)  # N
L_OPT_FULL = (0.724, 1.615)  # x segment length: the middle of the force-length bell
L_OPT_RESTRAIN = (0.874, 1.526)  # x segment length: its middle third
R_LOW = 0.001  # m
R_HIGH_PER_BL = 0.0633 * 2  # the widest half-width per BL, as a diameter
KINDS = ("per-joint", "profile")
# The tissue's ranges (a choice: the thesis gives none, docs/fitting.md says why): at 1 Hz
# and the target's 0.3 rad, the largest spring and damper take about 0.6 and 0.4 N*m, a
# third of what the thesis' robot-test muscles can (30 N x 0.095 m / 2 = 1.4 N*m).
TISSUE_STIFFNESS_RANGE = (0.0, 2.0)  # N*m/rad
TISSUE_DAMPING_RANGE = (0.0, 0.2)  # N*m*s/rad
# The tendon ratio's range (a choice, docs/fitting.md): axial muscles end on short myosepta,
# not on long tendons; at ratio 1 the shipped fit's head joints already stop moving.
TENDON_RATIO_RANGE = (0.0, 1.0)
# The CPG's open parameters under ``+cpg``, keys of the CPG file (`salamuscle.io.cpg_file`),
# one value for the whole body. The gains span the study's (docs/cpg.md): past about
# 10 rad/s the feedback can stall the chain; the wave speed spans the timing study's.
CPG_RANGES = {
    "feedback_phase": (-10.0, 10.0),  # rad/s per unit stretch
    "feedback_amplitude": (-0.5, 0.5),  # per unit stretch
    "feedback_lead": (0.0, 0.3),  # s: up to a 62 degree lead at 1 Hz
    "emg_wave_speed": (0.7, 2.0),  # BL per cycle
}
# The drive mapping's burst law (`salamuscle.model.cpg.DriveMapping`), which a space file
# may open: a CPG file's [mapping] keys. Its frequency law is not among them: the drive is
# not measured, so a law and its drives are one choice (docs/fitting.md).
CPG_MAPPING_KEYS = ("amplitude_slope", "amplitude_offset")
# What a space file's [cpg] table may open besides: the chain's coupling weights (1/s;
# Ijspeert et al. 2007 use 10), the drive (inside the mapping's range; each set then beats
# at its drive's frequency and is scored there) and the burst law.
CPG_KEYS = (*CPG_RANGES, "body_coupling", "contralateral_coupling", "drive", *CPG_MAPPING_KEYS)
# The keys whose range may be one pair per joint (the CPG file's per-joint gains).
CPG_PER_JOINT = ("feedback_phase", "feedback_amplitude", "feedback_lead")


@dataclass(frozen=True)
class Extension:
    """A per-joint parameter a space may open beyond the thesis' (``key`` as in
    `MuscleParameters`): its ceiling (values above it are a unit slip) and unit, and
    whether a profile space scales its one value by the weight profile (else the value is
    the same at every joint)."""

    key: str
    ceiling: float
    unit: str
    by_weight: bool


EXTENSIONS = (
    Extension("tissue_stiffness", TISSUE_STIFFNESS_MAX, " N*m/rad", True),
    Extension("tissue_damping", TISSUE_DAMPING_MAX, " N*m*s/rad", True),
    Extension("tendon_ratio", TENDON_RATIO_MAX, "", False),
    Extension("fast_fraction", 1.0, "", False),
)
# A thesis space's suffix and the extensions it opens, over these ranges.
SUFFIXES = {
    "+tissue": {"tissue_stiffness": TISSUE_STIFFNESS_RANGE, "tissue_damping": TISSUE_DAMPING_RANGE},
    "+tendon": {"tendon_ratio": TENDON_RATIO_RANGE},
    "+fibres": {"fast_fraction": (0.0, 1.0)},
}
CPG_SUFFIX = "+cpg"


@dataclass(frozen=True)
class ParameterSpace:
    """A box of muscle parameters for a robot of ``n_joints`` joints at ``frequency`` Hz.

    ``per-joint``: ``f_max``, ``l_opt``, ``r`` are (low, high) arrays of shape (n_joints,).
    ``profile``: ``l_opt`` per joint as above; ``f_max`` and ``r`` are (low, high) scalars of
    the profile maxima, scaled joint by joint by ``f_max_profile`` and ``r_profile``
    (n_joints,). Units: N, m, m; the time lag (s) spans a period (`to_physical`). With
    ranges for `EXTENSIONS` (``tissue_stiffness`` and ``tissue_damping``, N*m/rad and
    N*m*s/rad, both or neither; ``tendon_ratio``; ``fast_fraction``): per joint, or in a
    profile space one scalar pair, scaled by ``f_max_profile`` where the extension says so.
    ``cpg``: the sets swim a CPG whose `CPG_KEYS` named here are open, each over one
    (low, high) pair or, for the feedback gains (`CPG_PER_JOINT`), one pair of (n_joints,)
    arrays; in `CPG_KEYS`' order.
    """

    name: str
    kind: str
    frequency: float
    f_max: tuple[np.ndarray, np.ndarray]
    l_opt: tuple[np.ndarray, np.ndarray]
    r: tuple[np.ndarray, np.ndarray]
    f_max_profile: np.ndarray | None = None
    r_profile: np.ndarray | None = None
    tissue_stiffness: tuple[np.ndarray, np.ndarray] | None = None
    tissue_damping: tuple[np.ndarray, np.ndarray] | None = None
    tendon_ratio: tuple[np.ndarray, np.ndarray] | None = None
    fast_fraction: tuple[np.ndarray, np.ndarray] | None = None
    cpg: dict[str, tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError(f"space kind must be one of {', '.join(KINDS)}, got {self.kind!r}.")
        if not self.frequency > 0:
            raise InputError(f"frequency must be > 0 Hz, got {self.frequency!r}.")
        if (self.tissue_stiffness is None) != (self.tissue_damping is None):
            raise InputError(
                f"space {self.name!r}: give both tissue ranges (stiffness and damping) or none."
            )
        ranges = [("f_max", self.f_max), ("l_opt", self.l_opt), ("r", self.r)]
        ranges += [(ext.key, pair) for ext, pair in self.extensions]
        for label, (low, high) in ranges:
            low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
            if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
                raise InputError(f"space {self.name!r}: the {label} range must be finite.")
            if np.any(low > high) or np.any(low < 0):
                raise InputError(
                    f"space {self.name!r}: the {label} range must satisfy 0 <= low <= high, "
                    f"got {low.tolist()} to {high.tolist()}."
                )
        for ext, (_, high) in self.extensions:
            if np.any(np.asarray(high, dtype=float) > ext.ceiling):
                raise InputError(
                    f"space {self.name!r}: the {ext.key} range must stay at or below "
                    f"{ext.ceiling:g}{ext.unit}, got {np.max(high):g}."
                )
        if np.any(np.asarray(self.l_opt[0]) <= 0):
            raise InputError(f"space {self.name!r}: l_opt must stay above 0 m.")
        for key, (low, high) in (self.cpg or {}).items():
            if key not in CPG_KEYS:
                raise InputError(
                    f"space {self.name!r}: the CPG opens {', '.join(CPG_KEYS)}, not {key!r}."
                )
            low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
            shapes = [(), (self.n_joints,)] if key in CPG_PER_JOINT else [()]
            if low.shape not in shapes or high.shape != low.shape:
                each = f" or one pair per joint ({self.n_joints})" if len(shapes) > 1 else ""
                raise InputError(
                    f"space {self.name!r}: the CPG's {key} range must be one [low, high]"
                    f"{each}, got shapes {low.shape} and {high.shape}."
                )
            if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
                raise InputError(
                    f"space {self.name!r}: the CPG's {key} range must be finite with "
                    f"low <= high, got {low.tolist()!r} to {high.tolist()!r}."
                )
            if key.endswith("coupling") and np.any(low < 0):
                raise InputError(
                    f"space {self.name!r}: the CPG's {key} must stay at or above 0 1/s, "
                    f"got {low.tolist()!r}."
                )
            mapping = DriveMapping()  # the sets' own: a space opens only its burst law
            if key == "drive" and not mapping.low <= low <= high <= mapping.high:
                raise InputError(
                    f"space {self.name!r}: the CPG's drive range must lie inside the drive "
                    f"mapping's [{mapping.low:g}, {mapping.high:g}] (a drive outside stops "
                    f"the oscillators), got {float(low):g} to {float(high):g}."
                )
        if self.kind == "profile" and (self.f_max_profile is None or self.r_profile is None):
            raise InputError(f"space {self.name!r}: a profile space needs both profiles.")

    @property
    def n_joints(self) -> int:
        return np.asarray(self.l_opt[0]).size

    @property
    def has_tissue(self) -> bool:
        """Whether the space opens the joints' tissue spring and damper."""
        return self.tissue_stiffness is not None

    @property
    def extensions(self) -> list[tuple[Extension, tuple]]:
        """The extensions the space opens, in `EXTENSIONS`' order, with their ranges."""
        pairs = [(ext, getattr(self, ext.key)) for ext in EXTENSIONS]
        return [(ext, pair) for ext, pair in pairs if pair is not None]

    @property
    def names(self) -> list[str]:
        """One name per dimension, e.g. ``f_max[1]``, ``l_opt[8]``, ``tissue_stiffness[3]``,
        ``time_lag``; a profile space's extensions are ``tissue_stiffness_profile`` (scaled
        by the weight profile) or ``tendon_ratio`` (one value for every joint)."""
        joints = range(1, self.n_joints + 1)
        extensions = [ext for ext, _ in self.extensions]
        if self.kind == "per-joint":
            keys = ("f_max", "l_opt", "r", *(ext.key for ext in extensions))
            names = [f"{p}[{j}]" for p in keys for j in joints]
        else:
            names = [f"l_opt[{j}]" for j in joints] + ["f_max_profile", "r_profile"]
            names += [ext.key + ("_profile" if ext.by_weight else "") for ext in extensions]
        return [*names, *self._cpg_names(), "time_lag"]

    def _cpg_names(self) -> list[str]:
        """The CPG's dimensions: ``cpg_KEY``, or ``cpg_KEY[j]`` for a per-joint range."""
        names = []
        for key, (low, _) in (self.cpg or {}).items():
            if np.ndim(low) == 0:
                names.append(f"cpg_{key}")
            else:
                names += [f"cpg_{key}[{j}]" for j in range(1, np.size(low) + 1)]
        return names

    @property
    def dimension(self) -> int:
        return len(self.names)

    @property
    def beat_range(self) -> tuple[float, float]:
        """The lowest and highest intrinsic frequency (Hz) a set of the space swims at: the
        space's frequency, or, where the CPG's drive is open, those of its range's ends
        (`salamuscle.model.cpg.DriveMapping`'s frequency law)."""
        if not self.opens_drive:
            return self.frequency, self.frequency
        mapping = DriveMapping()
        low, high = (float(mapping.frequency(d)) for d in self.cpg["drive"])
        return low, high

    @property
    def opens_drive(self) -> bool:
        """Whether each set's CPG beats at a drive of its own (the space opens the drive)."""
        return self.cpg is not None and "drive" in self.cpg

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper physical bound of every dimension (D,)."""
        n = self.n_joints

        def arr(v):
            return np.broadcast_to(np.asarray(v, dtype=float), (n,))

        extensions = [pair for _, pair in self.extensions]
        if self.kind == "per-joint":
            parts = [self.f_max, self.l_opt, self.r, *extensions]
            low = np.concatenate([arr(p[0]) for p in parts])
            high = np.concatenate([arr(p[1]) for p in parts])
        else:
            scalars = [self.f_max, self.r, *extensions]
            low = np.concatenate([arr(self.l_opt[0]), [float(p[0]) for p in scalars]])
            high = np.concatenate([arr(self.l_opt[1]), [float(p[1]) for p in scalars]])
        cpg = list((self.cpg or {}).values())
        low = np.concatenate([low, *(np.ravel(p[0]) for p in cpg), [0.0]])
        high = np.concatenate([high, *(np.ravel(p[1]) for p in cpg), [1.0 / self.beat_range[0]]])
        return low, high

    def to_physical(self, unit: np.ndarray) -> np.ndarray:
        """Unit-box points (P, D) to physical values (P, D); the time lag wraps into
        [0, 1/f), so the unit box's upper face is the same as its lower. Where the drive is
        open (`opens_drive`), f is each set's own frequency: the lag's unit coordinate is the
        fraction of that set's period, so every set can take any phase."""
        unit = np.atleast_2d(np.asarray(unit, dtype=float))
        if unit.shape[-1] != self.dimension:
            raise InputError(
                f"space {self.name!r} has {self.dimension} dimensions, got points of "
                f"{unit.shape[-1]}."
            )
        if np.any(~np.isfinite(unit)) or np.any((unit < 0) | (unit > 1)):
            raise InputError("unit-box points must lie in [0, 1].")
        low, high = self.bounds
        phys = low + unit * (high - low)
        if self.opens_drive:
            drive = phys[:, self.names.index("cpg_drive")]
            phys[:, -1] = np.mod(unit[:, -1], 1.0) / DriveMapping().frequency(drive)
        else:
            phys[:, -1] = np.mod(phys[:, -1], 1.0 / self.frequency)
        return phys

    def decode(self, unit: np.ndarray) -> MuscleParameters:
        """Unit-box points (P, D) to P sets of muscle parameters."""
        phys = self.to_physical(unit)
        n = self.n_joints
        extensions = {}
        if self.kind == "per-joint":
            f_max, l_opt, r = phys[:, :n], phys[:, n : 2 * n], phys[:, 2 * n : 3 * n]
            for i, (ext, _) in enumerate(self.extensions):
                extensions[ext.key] = phys[:, (3 + i) * n : (4 + i) * n]
        else:
            l_opt = phys[:, :n]
            f_max = phys[:, n : n + 1] * self.f_max_profile
            r = phys[:, n + 1 : n + 2] * self.r_profile
            for i, (ext, _) in enumerate(self.extensions):
                scale = self.f_max_profile if ext.by_weight else np.ones(n)
                extensions[ext.key] = phys[:, n + 2 + i : n + 3 + i] * scale
        if "tendon_ratio" in extensions:  # the range's stiffest sliver is the rigid tendon
            ratio = extensions["tendon_ratio"]
            extensions["tendon_ratio"] = np.where(ratio < TENDON_RATIO_MIN, 0.0, ratio)
        return MuscleParameters(f_max, l_opt, r, phys[:, -1], **extensions)

    def encode(self, params: MuscleParameters) -> np.ndarray:
        """The unit-box points (P, D) of the sets ``params`` (the inverse of `decode`), for a
        per-joint space; the CPG's dimensions at their ranges' centres. A value outside its
        range is refused, naming it; a parameter the space holds fixed (low = high) encodes
        as 0."""
        if self.kind != "per-joint":
            raise InputError(
                f"space {self.name!r} is a profile space: a set encodes into a per-joint "
                "space only (its F_max and r are not a profile's)."
            )
        if params.n_joints != self.n_joints:
            raise InputError(
                f"the set has {params.n_joints} joints, space {self.name!r} {self.n_joints}."
            )
        parts = [params.f_max, params.l_opt, params.r]
        for ext, _ in self.extensions:
            value = getattr(params, ext.key)
            if value is None:
                raise InputError(f"space {self.name!r} opens {ext.key}, which the set has not.")
            parts.append(value)
        k = len(self._cpg_names())
        cpg = np.full((params.n_sets, k), np.nan)  # a set has no CPG: its centre, below
        phys = np.concatenate([*parts, cpg, params.time_lag[:, None]], axis=1)
        low, high = self.bounds
        width = high - low
        unit = np.where(width > 0, (phys - low) / np.where(width > 0, width, 1.0), 0.0)
        unit[:, unit.shape[1] - 1 - k : -1] = 0.5
        if self.opens_drive:  # a share of the centre drive's period
            drive = 0.5 * sum(self.cpg["drive"])
            unit[:, -1] = np.mod(params.time_lag * DriveMapping().frequency(drive), 1.0)
        tolerance = 1e-9
        outside = (unit < -tolerance) | (unit > 1 + tolerance)
        if outside.any():
            i, d = np.argwhere(outside)[0]
            raise InputError(
                f"the set's {self.names[d]} = {phys[i, d]:.6g} lies outside space "
                f"{self.name!r}'s range [{low[d]:.6g}, {high[d]:.6g}]."
            )
        return np.clip(unit, 0.0, 1.0)

    def cpg_tables(self, unit: np.ndarray) -> list[dict] | None:
        """Each unit-box point's CPG (P,) as the table of a CPG file (`salamuscle.io.cpg_file`;
        the burst law's keys in its ``mapping`` table), None for a space that does not
        drive its sets with one."""
        if self.cpg is None:
            return None
        phys = self.to_physical(unit)
        k = len(self._cpg_names())
        values = phys[:, -1 - k : -1]
        tables = []
        for row in values:
            table, at = {}, 0
            for key, (low, _) in self.cpg.items():
                size = np.size(low)
                part = row[at : at + size]
                value = float(part[0]) if np.ndim(low) == 0 else part.tolist()
                if key in CPG_MAPPING_KEYS:
                    table.setdefault("mapping", {})[key] = value
                else:
                    table[key] = value
                at += size
            tables.append(table)
        return tables


def carried_parameters(params: MuscleParameters, source: Robot, robot: Robot) -> MuscleParameters:
    """The sets ``params`` of robot ``source`` carried along the body to ``robot``, by the
    rules the spaces' ranges scale by: each per-joint value interpolated at ``robot``'s
    joint positions (BL; held beyond the end joints), l_opt then scaled by the segment
    length (d_j over the source's at that position), r by the body length; F_max, the
    tissue, the tendon ratio, the fast-fibre share and the time lag as they are."""
    if params.n_joints != source.n_joints:
        raise InputError(
            f"the set has {params.n_joints} joints, its robot {source.name!r} {source.n_joints}."
        )
    here, there = source.joint_positions_bl, robot.joint_positions_bl

    def carry(values):
        return None if values is None else np.array([np.interp(there, here, v) for v in values])

    segment = np.interp(there, here, source.segment_lengths[: source.n_joints])
    return MuscleParameters(
        carry(params.f_max),
        carry(params.l_opt) * robot.segment_lengths[: robot.n_joints] / segment,
        carry(params.r) * robot.reference_length / source.reference_length,
        params.time_lag.copy(),
        carry(params.tissue_stiffness),
        carry(params.tissue_damping),
        carry(params.tendon_ratio),
        carry(params.fast_fraction),
    )


def _profile_at(robot: Robot, profile: np.ndarray) -> np.ndarray:
    """A salamander-robot joint profile at ``robot``'s joint positions (BL)."""
    salamander = morphology.preset("salamander").joint_positions_bl
    if robot.n_joints == salamander.size and np.allclose(robot.joint_positions_bl, salamander):
        return np.asarray(profile, dtype=float).copy()
    return np.interp(robot.joint_positions_bl, salamander, profile)


def thesis_space(name: str, robot: Robot, frequency: float = 1.0) -> ParameterSpace:
    """One of the thesis' spaces, ``full``, ``full-restrain`` or ``profile`` (any case), for
    ``robot`` at ``frequency`` Hz; with `SUFFIXES` (``+tissue``, ``+tendon``, ``+fibres``,
    in any order), the same space opening those extensions over their ranges."""
    key = name.lower()
    if key.endswith(CPG_SUFFIX):
        base = thesis_space(key.removesuffix(CPG_SUFFIX), robot, frequency)
        if base.cpg is not None:
            raise InputError(f"parameter space {name!r} names {CPG_SUFFIX} twice.")
        return replace(base, name=base.name + CPG_SUFFIX, cpg=dict(CPG_RANGES))
    for suffix, ranges in SUFFIXES.items():
        if key.endswith(suffix):
            base = thesis_space(key.removesuffix(suffix), robot, frequency)
            if any(getattr(base, extension) is not None for extension in ranges):
                raise InputError(f"parameter space {name!r} names {suffix} twice.")
            per_joint = base.kind == "per-joint"
            opened = {k: _extension_range(v, base.n_joints, per_joint) for k, v in ranges.items()}
            return replace(base, name=base.name + suffix, **opened)
    d = robot.segment_lengths
    r = (R_LOW, R_HIGH_PER_BL * robot.reference_length)
    n = robot.n_joints
    full_l = (L_OPT_FULL[0] * d, L_OPT_FULL[1] * d)
    if key == "full":
        return ParameterSpace(
            "Full", "per-joint", frequency, _per_joint(F_MAX_RANGE, n), full_l, _per_joint(r, n)
        )
    if key == "full-restrain":
        restrain = (L_OPT_RESTRAIN[0] * d, L_OPT_RESTRAIN[1] * d)
        return ParameterSpace(
            "Full-restrain",
            "per-joint",
            frequency,
            _per_joint(F_MAX_RANGE, n),
            restrain,
            _per_joint(r, n),
        )
    if key == "profile":
        return ParameterSpace(
            "Profile",
            "profile",
            frequency,
            F_MAX_RANGE,
            full_l,
            r,
            _profile_at(robot, reference.weight_profile().value),
            _profile_at(robot, reference.width_profile().value),
        )
    raise InputError(
        f"unknown parameter space {name!r}; choose full, full-restrain or profile (each "
        f"optionally with {', '.join(SUFFIXES)} and {CPG_SUFFIX}) or a .toml file."
    )


def _per_joint(pair, n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full(n, float(pair[0])), np.full(n, float(pair[1]))


def _extension_range(pair, n: int, per_joint: bool):
    return _per_joint(pair, n) if per_joint else (float(pair[0]), float(pair[1]))


_SPACE_KEYS = {"name", "kind", "f_max", "l_opt", "r", "f_max_profile", "r_profile"}
_EXTENSION_KEYS = {ext.key for ext in EXTENSIONS}


def space_from_toml(path: str | Path, robot: Robot, frequency: float = 1.0) -> ParameterSpace:
    """A user-defined space (docs/formats.md): ``kind`` per-joint or profile, and for each
    of ``f_max``, ``l_opt``, ``r`` either one ``[low, high]`` for every joint or one pair
    per joint (profile spaces: one pair for ``f_max`` and ``r``, the profile maxima, and
    optional ``f_max_profile``/``r_profile`` lists; default the thesis' profiles), and
    optionally ``tissue_stiffness`` and ``tissue_damping`` ranges, both or neither, and
    ``tendon_ratio`` and ``fast_fraction`` ranges, like ``f_max`` (N*m/rad, N*m*s/rad, 1,
    1), and a ``[cpg]`` table of `CPG_KEYS` ranges, each one [low, high] or, for the
    feedback gains, one per joint."""
    where = str(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(
        where, data, _SPACE_KEYS | _EXTENSION_KEYS | {"cpg"}, {"kind", "f_max", "l_opt", "r"}
    )
    kind = data["kind"]
    if kind not in KINDS:
        raise InputError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}.")
    n = robot.n_joints

    def pairs(key: str, per_joint: bool, value=None) -> tuple[np.ndarray, np.ndarray]:
        value = data[key] if value is None else value
        if isinstance(value, list) and len(value) == 2 and not isinstance(value[0], list):
            low, high = (tomlfile.number(where, key, v) for v in value)
            return (np.full(n, low), np.full(n, high)) if per_joint else (low, high)
        if per_joint and isinstance(value, list) and all(isinstance(v, list) for v in value):
            if len(value) != n:
                raise InputError(f"{where}: {key} needs {n} [low, high] pairs, got {len(value)}.")
            rows = [tomlfile.numbers(where, key, v, 2) for v in value]
            return np.array([lo for lo, _ in rows]), np.array([hi for _, hi in rows])
        shape = "[low, high] or one [low, high] per joint" if per_joint else "[low, high]"
        raise InputError(f"{where}: {key} must be {shape}, got {value!r}.")

    per_joint = kind == "per-joint"
    profiles = {}
    if not per_joint:
        for key, default in (
            ("f_max_profile", reference.weight_profile().value),
            ("r_profile", reference.width_profile().value),
        ):
            given = data.get(key)
            profiles[key] = (
                np.array(tomlfile.numbers(where, key, given, n))
                if given is not None
                else _profile_at(robot, default)
            )
    elif "f_max_profile" in data or "r_profile" in data:
        raise InputError(f"{where}: profiles belong to a profile space, not a per-joint one.")
    extensions = {key: pairs(key, per_joint) for key in sorted(_EXTENSION_KEYS) if key in data}
    cpg = None
    if "cpg" in data:
        table = data["cpg"]
        if not isinstance(table, dict) or not table:
            raise InputError(
                f"{where}: cpg must be a table of the CPG's ranges ({', '.join(CPG_KEYS)})."
            )
        tomlfile.check_keys(f"{where} [cpg]", table, set(CPG_KEYS), set())
        cpg = {}
        for key in CPG_KEYS:  # a fixed order: the dimensions' and the tables'
            if key in table:
                each = key in CPG_PER_JOINT and not _is_pair(table[key])
                cpg[key] = pairs(key, each, table[key])
    return ParameterSpace(
        str(data.get("name", Path(path).stem)),
        kind,
        frequency,
        pairs("f_max", per_joint),
        pairs("l_opt", True),
        pairs("r", per_joint),
        profiles.get("f_max_profile"),
        profiles.get("r_profile"),
        **extensions,
        cpg=cpg,
    )


def _is_pair(value) -> bool:
    """Whether a TOML range is one [low, high] (else, one per joint)."""
    return isinstance(value, list) and len(value) == 2 and not isinstance(value[0], list)


def load_space(spec: str, robot: Robot, frequency: float = 1.0) -> ParameterSpace:
    """A thesis space by name, or a TOML file when ``spec`` ends in ``.toml``."""
    if spec.endswith(".toml"):
        return space_from_toml(spec, robot, frequency)
    return thesis_space(spec, robot, frequency)
