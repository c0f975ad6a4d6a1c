"""The muscle parameters a fit opens and a swim takes (`MuscleParameters`, P sets at once)
and the joints' mechanical stops (`JointLimits`): descriptions, checked when made, that
`salamuscle.simulate` packs into the engine's tables."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.tendon import TENDON_RATIO_MAX, TENDON_RATIO_MIN

TISSUE_STIFFNESS_MAX = 100.0  # N*m/rad
TISSUE_DAMPING_MAX = 10.0  # N*m*s/rad


@dataclass(frozen=True)
class MuscleParameters:
    """Open parameters of P sets: arrays (P, n_joints) of the muscles' F_max (N), l_opt (m)
    and the joint width r (m), a per-set stimulation time lag (s, shape (P,)), and the
    joints' parallel tissue (thesis fig. 6.2), a linear torsional spring
    ``tissue_stiffness`` (N*m/rad) and damper ``tissue_damping`` (N*m*s/rad), zero unless
    given. The tissue's ceilings (`TISSUE_STIFFNESS_MAX`, `TISSUE_DAMPING_MAX`) lie far
    above any joint's muscles (at most about 20 N*m): a larger value is a unit slip.
    ``tendon_ratio`` (P, n_joints), 0 unless given (the thesis' rigid muscle): each muscle
    is a muscle-tendon unit whose tendon's slack length is this ratio times its fibre's
    optimum (`salamuscle.model.tendon`): 0 or in [`tendon.TENDON_RATIO_MIN`,
    `tendon.TENDON_RATIO_MAX`]. ``fast_fraction`` (P, n_joints) in [0, 1], None unless
    given (the thesis' one fibre population): each muscle is slow and fast fibres, this
    share of F_max fast (`salamuscle.model.fibres`), for every set of the batch."""

    f_max: np.ndarray
    l_opt: np.ndarray
    r: np.ndarray
    time_lag: np.ndarray
    tissue_stiffness: np.ndarray | None = None
    tissue_damping: np.ndarray | None = None
    tendon_ratio: np.ndarray | None = None
    fast_fraction: np.ndarray | None = None

    def __post_init__(self) -> None:
        f_max = np.atleast_2d(validation.at_least("f_max", self.f_max, 0.0, " N"))
        l_opt = np.atleast_2d(validation.positive("l_opt", self.l_opt, " m"))
        r = np.atleast_2d(validation.at_least("r", self.r, 0.0, " m"))
        if not f_max.shape == l_opt.shape == r.shape:
            raise InputError(
                f"f_max, l_opt and r must have one shape (sets, joints), got {f_max.shape}, "
                f"{l_opt.shape} and {r.shape}."
            )
        lag = np.broadcast_to(
            validation.at_least("time_lag", self.time_lag, 0.0, " s"), f_max.shape[:1]
        ).copy()
        values = {"f_max": f_max, "l_opt": l_opt, "r": r, "time_lag": lag}
        for name, ceiling, unit in (
            ("tissue_stiffness", TISSUE_STIFFNESS_MAX, " N*m/rad"),
            ("tissue_damping", TISSUE_DAMPING_MAX, " N*m*s/rad"),
            ("tendon_ratio", TENDON_RATIO_MAX, ""),
        ):
            given = getattr(self, name)
            tissue = np.zeros(f_max.shape) if given is None else _tissue(name, given, f_max.shape)
            validation.in_closed(name, tissue, 0.0, ceiling, unit)
            values[name] = tissue
        too_stiff = (values["tendon_ratio"] > 0) & (values["tendon_ratio"] < TENDON_RATIO_MIN)
        if too_stiff.any():
            raise InputError(
                f"tendon_ratio must be 0 (a rigid tendon) or at least {TENDON_RATIO_MIN:g}, got "
                f"{values['tendon_ratio'][too_stiff][0]:g}: a shorter tendon is stiffer than "
                "the engine's step resolves."
            )
        if self.fast_fraction is not None:
            fast = _tissue("fast_fraction", self.fast_fraction, f_max.shape)
            values["fast_fraction"] = validation.in_closed("fast_fraction", fast, 0.0, 1.0)
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @classmethod
    def uniform(
        cls,
        n_joints: int,
        f_max: float = 30.0,
        l_opt: float = 0.090,
        r: float = 0.095,
        time_lag: float = 0.0,
        n_sets: int = 1,
        tissue_stiffness: float = 0.0,
        tissue_damping: float = 0.0,
        tendon_ratio: float = 0.0,
    ) -> MuscleParameters:
        """The same values on every joint; defaults are the thesis' robot test (ch. 5)."""
        shape = (n_sets, n_joints)
        return cls(
            np.full(shape, float(f_max)),
            np.full(shape, float(l_opt)),
            np.full(shape, float(r)),
            np.full(n_sets, float(time_lag)),
            np.full(shape, float(tissue_stiffness)),
            np.full(shape, float(tissue_damping)),
            np.full(shape, float(tendon_ratio)),
        )

    @property
    def has_tissue(self) -> bool:
        """Whether any joint of any set has a tissue spring or damper."""
        return bool(self.tissue_stiffness.any() or self.tissue_damping.any())

    @property
    def n_sets(self) -> int:
        return self.f_max.shape[0]

    @property
    def n_joints(self) -> int:
        return self.f_max.shape[1]

    def select(self, sets: int | slice | ArrayLike) -> MuscleParameters:
        """The sets at ``sets`` (an index, a slice or indices), still a batch."""
        index = selected_sets(sets, self.n_sets)
        return MuscleParameters(
            self.f_max[index],
            self.l_opt[index],
            self.r[index],
            self.time_lag[index],
            self.tissue_stiffness[index],
            self.tissue_damping[index],
            self.tendon_ratio[index],
            None if self.fast_fraction is None else self.fast_fraction[index],
        )

    @property
    def has_tendons(self) -> bool:
        """Whether any muscle of any set has a tendon."""
        return bool(self.tendon_ratio.any())

    @property
    def has_fibre_types(self) -> bool:
        """Whether the muscles are two fibre populations (`salamuscle.model.fibres`), not one."""
        return self.fast_fraction is not None

    @property
    def fibre_optimum(self) -> np.ndarray:
        """The fibres' optimum length (m), (P, n_joints): l_opt / (1 + tendon ratio)."""
        return self.l_opt / (1.0 + self.tendon_ratio)


def _tissue(name: str, value: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    """A tissue parameter broadcast to (sets, joints), refused in one sentence otherwise."""
    array = np.atleast_2d(validation.finite(name, value))
    try:
        return np.broadcast_to(array, shape).copy()
    except ValueError:
        raise InputError(
            f"{name} must have the shape (sets, joints) {shape} of f_max, got {array.shape}."
        ) from None


def selected_sets(sets, n_sets: int) -> np.ndarray:
    """Indices (1-D) of the sets a user selects, each checked against ``n_sets``."""
    index = np.arange(n_sets)[sets] if isinstance(sets, slice) else np.atleast_1d(sets)
    if index.dtype.kind not in "iu" or index.ndim != 1 or index.size == 0:
        raise InputError(f"select sets by an index, a slice or indices, got {sets!r}.")
    bad = (index < -n_sets) | (index >= n_sets)
    if bad.any():
        raise InputError(
            f"set {int(index[bad][0])} is outside the {n_sets} sets (0..{n_sets - 1})."
        )
    return np.mod(index, n_sets)


@dataclass(frozen=True)
class JointLimits:
    """Mechanical stops of every joint: beyond +-``angle`` (rad) a spring of ``stiffness``
    (N*m/rad) and a damper of ``damping`` (N*m*s/rad) push back. The defaults (90 degrees)
    are a choice: the thesis gives no range; without stops a joint whose muscles have a
    tiny r folds the body over itself."""

    angle: float = math.pi / 2
    stiffness: float = 50.0
    damping: float = 0.5

    def __post_init__(self) -> None:
        validation.in_open("joint limit", self.angle, 0.0, math.pi, " rad")
        validation.at_least("joint limit stiffness", self.stiffness, 0.0, " N*m/rad")
        validation.at_least("joint limit damping", self.damping, 0.0, " N*m*s/rad")
