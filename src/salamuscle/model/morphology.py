"""Robot descriptions and presets (MODEL.md section 1): pure data, frozen dataclasses.

Lengths in m, masses in kg. A robot is a chain of rigid modules from the head backwards;
joint i (i = 1 .. n_modules - 1) sits between module i-1 and module i, each driven by a
pair of virtual muscles. An optional passive tail of spring-jointed plates follows the
last module; its first spring is the fixation of the tail to that module.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salamuscle import reference
from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError

MODULE_LENGTH = 0.095
MODULE_HEIGHT = 0.056
BODY_WIDTH, BODY_MASS = 0.045, 0.18
LIMB_WIDTH, LIMB_MASS = 0.065, 0.28
TAIL_LENGTH, TAIL_HEIGHT, TAIL_THICKNESS = 0.250, 0.059, 0.001
TAIL_DENSITY = 1200.0  # kg/m^3, a plastic plate (assumption, MODEL.md 1)
TAIL_SEGMENTS = 10
LIMB_MODULES = (1, 5)  # modules behind the head that carry limbs
# s: the steps at which these bodies swim within 1 % of their converged speed, where the
# engine's 2 ms gives 35 % (realistic-30's light links) and 3.9 % (the fish's short body)
# off (docs/engine.md, "Steps per preset").
REALISTIC_30_STEP = 2.5e-4
FISH_STEP = 1e-3


@dataclass(frozen=True)
class Module:
    """One rigid segment: length along the body, width, height (m) and mass (kg)."""

    kind: str
    length: float
    width: float
    height: float
    mass: float

    def __post_init__(self) -> None:
        for name in ("length", "width", "height", "mass"):
            value = getattr(self, name)
            if not value > 0:
                raise InputError(f"{self.kind} module {name} must be > 0, got {value!r}.")


@dataclass(frozen=True)
class Tail:
    """A passive plate cut into sub-segments joined by rotational springs (N*m/rad)."""

    segments: tuple[Module, ...]
    stiffness: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.stiffness) != len(self.segments):
            raise InputError(
                f"tail needs one spring per sub-segment ({len(self.segments)}), "
                f"got {len(self.stiffness)} spring constants."
            )
        for k in self.stiffness:
            if not k >= 0:
                raise InputError(f"tail spring constant must be >= 0 N*m/rad, got {k!r}.")

    @property
    def length(self) -> float:
        return sum(s.length for s in self.segments)


@dataclass(frozen=True)
class Robot:
    """A segmented swimmer: modules from the head back, and an optional tail.

    ``reference_length`` is the body length (m) that BL figures refer to; it stays the
    full robot's length when the tail is taken off, so joints keep their BL positions.
    ``step`` is the integration step (s) the body needs where the engine's default is too
    coarse for it (docs/engine.md, "Steps per preset"); None: the default.
    """

    name: str
    modules: tuple[Module, ...]
    tail: Tail | None = None
    reference_length: float = field(default=0.0)
    step: float | None = None

    def __post_init__(self) -> None:
        if self.step is not None and not self.step > 0:
            raise InputError(f"robot {self.name!r}: step must be > 0 s, got {self.step!r}.")
        if len(self.modules) < 2:
            raise InputError(
                f"robot {self.name!r} needs at least 2 modules, got {len(self.modules)}."
            )
        if self.reference_length == 0.0:
            object.__setattr__(self, "reference_length", self.length)
        if not self.reference_length > 0:
            raise InputError(f"reference_length must be > 0 m, got {self.reference_length!r}.")
        # Limb modules are actuated like body ones; only the head leads and only tail plates
        # follow the actuated chain.
        if self.modules[0].kind != "head" or any(
            m.kind in ("head", "tail") for m in self.modules[1:]
        ):
            raise InputError(
                f"robot {self.name!r}: the first module must be the head and no other module "
                "may be a head or a tail plate."
            )

    @property
    def n_joints(self) -> int:
        """Number of actuated joints (each with a left and a right muscle)."""
        return len(self.modules) - 1

    @property
    def length(self) -> float:
        """Total length (m), tail included."""
        return sum(m.length for m in self.modules) + (self.tail.length if self.tail else 0.0)

    @property
    def mass(self) -> float:
        """Total mass (kg), tail included."""
        tail = sum(s.mass for s in self.tail.segments) if self.tail else 0.0
        return sum(m.mass for m in self.modules) + tail

    @property
    def joint_positions(self) -> np.ndarray:
        """Distance of each actuated joint behind the snout tip (m)."""
        return np.cumsum([m.length for m in self.modules])[:-1]

    @property
    def joint_positions_bl(self) -> np.ndarray:
        """Actuated joint positions in body lengths behind the snout tip."""
        return self.joint_positions / self.reference_length

    @property
    def segment_lengths(self) -> np.ndarray:
        """Muscle rest length d of each actuated joint (m): the module behind the joint."""
        return np.array([m.length for m in self.modules[1:]])

    def without_tail(self) -> Robot:
        """The same robot with its tail taken off (BL positions unchanged)."""
        return Robot(f"{self.name}-no-tail", self.modules, None, self.reference_length, self.step)


def plastic_tail() -> Tail:
    """The robot's 0.25 m plastic tail as 10 spring-jointed plates (thesis 4.2.1, table 4.1)."""
    seg_length = TAIL_LENGTH / TAIL_SEGMENTS
    mass = seg_length * TAIL_HEIGHT * TAIL_THICKNESS * TAIL_DENSITY
    plate = Module("tail", seg_length, TAIL_THICKNESS, TAIL_HEIGHT, mass)
    stiffness = tuple(float(k) for k in reference.tail_spring_constants().value)
    return Tail((plate,) * TAIL_SEGMENTS, stiffness)


def _module(kind: str, width: float | None = None) -> Module:
    base_width, mass = (LIMB_WIDTH, LIMB_MASS) if kind == "limb" else (BODY_WIDTH, BODY_MASS)
    if width is None:
        return Module(kind, MODULE_LENGTH, base_width, MODULE_HEIGHT, mass)
    # Same length and height: mass in proportion to volume means in proportion to width.
    return Module(kind, MODULE_LENGTH, width, MODULE_HEIGHT, mass * width / base_width)


def _salamander_kinds() -> list[str]:
    return ["head"] + ["limb" if i in LIMB_MODULES else "body" for i in range(1, 9)]


def salamander(tail: bool = True, shaped: bool = False) -> Robot:
    """Head, 6 body and 2 limb modules and the plastic tail (thesis 1.4); ``shaped`` takes
    the widths of thesis table 4.2 with mass in proportion to volume."""
    kinds = _salamander_kinds()
    widths = reference.shaped_widths().width_m if shaped else [None] * len(kinds)
    modules = tuple(_module(k, w) for k, w in zip(kinds, widths, strict=True))
    name = "salamander-shaped" if shaped else "salamander"
    robot = Robot(name, modules, plastic_tail())
    return robot if tail else robot.without_tail()


def lamprey() -> Robot:
    """Head and 8 body modules (thesis fig 1.3)."""
    return Robot("lamprey", tuple(_module(k) for k in ["head"] + ["body"] * 8))


def fish() -> Robot:
    """One head, one body and one limb module (thesis fig 1.6)."""
    return Robot("fish", tuple(_module(k) for k in ("head", "body", "limb")), step=FISH_STEP)


def realistic_30(tail: bool = True) -> Robot:
    """30 equal segments over the salamander's module length, and its tail (thesis 6.1.1).

    Each segment takes the width of the salamander module that holds its midpoint and the
    mass of the stretch of modules it covers, so the body keeps its length, mass
    distribution and outline.
    """
    base = salamander(tail=True)
    lengths = np.array([m.length for m in base.modules])
    density = np.array([m.mass for m in base.modules]) / lengths
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    seg = edges[-1] / 30
    modules = []
    for i in range(30):
        front, back = i * seg, (i + 1) * seg
        overlap = np.clip(np.minimum(edges[1:], back) - np.maximum(edges[:-1], front), 0.0, None)
        source = base.modules[int(np.searchsorted(edges, (i + 0.5) * seg)) - 1]
        kind = "head" if i == 0 else "body"
        modules.append(Module(kind, seg, source.width, source.height, float(density @ overlap)))
    robot = Robot("realistic-30", tuple(modules), base.tail, step=REALISTIC_30_STEP)
    return robot if tail else robot.without_tail()


PRESETS = {
    "salamander": lambda tail: salamander(tail),
    "salamander-shaped": lambda tail: salamander(tail, shaped=True),
    "lamprey": lambda tail: lamprey(),
    "fish": lambda tail: fish(),
    "realistic-30": lambda tail: realistic_30(tail),
}
TAILED_PRESETS = ("salamander", "salamander-shaped", "realistic-30")


def preset(name: str, tail: bool = True) -> Robot:
    """A robot preset by name: one of `PRESETS`; ``tail`` applies to the tailed ones."""
    if name not in PRESETS:
        raise InputError(f"unknown robot preset {name!r}; choose one of {', '.join(PRESETS)}.")
    return PRESETS[name](tail)


def load_robot(spec: str, tail: bool = True) -> Robot:
    """A preset by name, or a robot TOML file when ``spec`` ends in ``.toml``; ``tail=False``
    takes the tail off either."""
    if spec.endswith(".toml"):
        robot = robot_from_toml(spec)
        return robot if tail or robot.tail is None else robot.without_tail()
    return preset(spec, tail)


_MODULE_KEYS = {"kind", "length", "width", "height", "mass"}
_TAIL_KEYS = {"segments", "length", "height", "thickness", "density", "stiffness"}
_ROBOT_KEYS = {"name", "reference_length", "modules", "tail", "step"}


def robot_from_toml(path: str | Path) -> Robot:
    """Read a robot description (docs/formats.md): modules from the head back, optional tail.

    Every module needs kind, length, width, height and mass (m, kg); the tail needs
    segments, length, height, thickness (m), density (kg/m^3) and one spring constant per
    segment (N*m/rad); an optional ``step`` (s) is the integration step the body needs.
    Unknown keys and inconsistent values are refused in one sentence.
    """
    data = tomlfile.load(path)
    tomlfile.check_keys(str(path), data, _ROBOT_KEYS, {"name", "modules"})
    modules = data["modules"]
    if not isinstance(modules, list) or not all(isinstance(m, dict) for m in modules):
        raise InputError(f"{path}: modules must be a list of [[modules]] tables.")
    built = []
    for i, m in enumerate(modules, start=1):
        where = f"{path}: module {i}"
        tomlfile.check_keys(where, m, _MODULE_KEYS, _MODULE_KEYS)
        built.append(
            Module(
                str(m["kind"]),
                *(tomlfile.number(where, k, m[k]) for k in ("length", "width", "height", "mass")),
            )
        )
    tail = None
    if "tail" in data:
        t = data["tail"]
        where = f"{path}: tail"
        tomlfile.check_keys(where, t, _TAIL_KEYS, _TAIL_KEYS)
        count = t["segments"]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise InputError(f"{where}: segments must be a whole number >= 1, got {count!r}.")
        length, height, thickness, density = (
            tomlfile.number(where, k, t[k]) for k in ("length", "height", "thickness", "density")
        )
        seg = length / count
        plate = Module("tail", seg, thickness, height, seg * height * thickness * density)
        stiffness = t["stiffness"]
        if not isinstance(stiffness, list):
            raise InputError(f"{where}: stiffness must be a list of {count} numbers.")
        tail = Tail(
            (plate,) * count, tuple(tomlfile.number(where, "stiffness", k) for k in stiffness)
        )
    reference_length = tomlfile.number(
        str(path), "reference_length", data.get("reference_length", 0.0)
    )
    step = tomlfile.number(str(path), "step", data["step"]) if "step" in data else None
    return Robot(str(data["name"]), tuple(built), tail, reference_length, step)
