"""Muscle parameter files: TOML with one value per actuated joint.

    f_max = [30.0, 30.0, ...]   # N
    l_opt = [0.090, ...]        # m
    r = [0.095, ...]            # m, the joint width the muscles act across
    time_lag = 0.0              # s, global delay of the stimulation
    tissue_stiffness = [...]    # N*m/rad, optional (default 0): the joint's parallel tissue
    tissue_damping = [...]      # N*m*s/rad, optional (default 0)
    tendon_ratio = [...]        # tendon slack length per fibre optimum, optional (default
                                # 0: the thesis' rigid muscle; `salamuscle.model.tendon`)
    fast_fraction = [...]       # share of F_max in fast fibres, optional (left out: one
                                # fibre population, the thesis'; docs/model.md)
    emg_wave_speed = 1.0        # BL per cycle, optional: the reconstructed EMG the set was
                                # fitted with; swims and the robot drive the set with it

`salamuscle swim --params FILE` reads it; fitting runs export the same format. Named sets
ship with the package (`NAMED_SETS`): ``fitted``, a fit of the salamander robot with its
tail to the thesis' target at 1 Hz (docs/fitting.md says how it was made and how to make
it again), ``fitted-robot``, the same fit with the robot's motors' armature in the engine
(docs/robot.md), ``fitted-realistic-30``, a fit of the realistic-30 robot with its tail
(driven by an EMG at the bending wave's speed, 0.7 BL per cycle; docs/fitting.md), and
``robot-test``, the thesis' robot-test muscles (chapter 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.model.emg import check_emg_wave_speed
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import MuscleParameters

KEYS = {"f_max", "l_opt", "r", "time_lag"}
OPTIONAL_KEYS = {"tissue_stiffness", "tissue_damping", "tendon_ratio", "fast_fraction"}
# What the set was fitted with beside the muscles: the stimulation, which a swim or the
# robot needs to drive the set as its fit did.
STIMULATION_KEYS = {"emg_wave_speed", "cpg"}


@dataclass(frozen=True)
class NamedSet:
    """A parameter set that ships with the package: made for the robot preset ``robot``
    (with its tail or not) at ``frequency`` Hz (None: for any robot and frequency), read
    from the packaged TOML ``file`` (None: the same values on every joint); the file says
    the EMG wave speed it was fitted with (`fitted_emg_wave_speed`)."""

    name: str
    description: str
    robot: str | None = None
    tail: bool = True
    frequency: float | None = None
    file: str | None = None

    def fits(self, robot: Robot, frequency: float) -> bool:
        """Whether this set was made for ``robot`` swimming at ``frequency`` Hz."""
        if self.robot is None:
            return True
        return robot == morphology.preset(self.robot, self.tail) and frequency == self.frequency

    def parameters(self, robot: Robot) -> MuscleParameters:
        if self.file is None:
            return MuscleParameters.uniform(robot.n_joints)
        if self.robot is not None and robot != morphology.preset(self.robot, self.tail):
            raise InputError(
                f"the parameter set {self.name!r} was fitted for robot {self.robot!r}"
                f"{'' if self.tail else ' without tail'}, not {robot.name!r}; give --params "
                "robot-test or a file."
            )
        with self.packaged_file() as path:
            return read_parameters(path, robot.n_joints)

    def packaged_file(self):
        """A context giving the path of the set's packaged TOML file."""
        resource = resources.files("salamuscle.reference").joinpath("data", self.file)
        return resources.as_file(resource)


NAMED_SETS = {
    s.name: s
    for s in (
        NamedSet(
            "fitted",
            "CMA-ES fit (200 x 200) of the salamander robot with its tail to thesis table 2.1 "
            "at 1 Hz, searched at the default step",
            robot="salamander",
            tail=True,
            frequency=1.0,
            file="fitted_salamander_1hz.toml",
        ),
        NamedSet(
            "fitted-robot",
            "the same fit made with the robot's motors in the engine (fit --motor-armature "
            "0.005): what the emulated modules swim at 1.06x its error",
            robot="salamander",
            tail=True,
            frequency=1.0,
            file="fitted_robot_salamander_1hz.toml",
        ),
        NamedSet(
            "fitted-realistic-30",
            "CMA-ES fit (32 x 540, 10 minutes) of the realistic-30 robot with its tail to "
            "thesis table 2.1 carried to its joints at 1 Hz, its EMG travelling 0.7 BL per "
            "cycle, searched at its own step",
            robot="realistic-30",
            tail=True,
            frequency=1.0,
            file="fitted_realistic_30_1hz.toml",
        ),
        NamedSet(
            "robot-test",
            "the thesis' robot-test muscles (chapter 5): F_max 30 N, l_opt 0.090 m, "
            "r 0.095 m on every joint, no time lag",
        ),
    )
}


def default_set(robot: Robot, frequency: float) -> NamedSet:
    """The set a swim takes when given none: ``fitted`` where it was made for this robot
    and frequency, else ``robot-test``."""
    fitted = NAMED_SETS["fitted"]
    return fitted if fitted.fits(robot, frequency) else NAMED_SETS["robot-test"]


def load_parameters(spec: str | Path, robot: Robot) -> tuple[MuscleParameters, str]:
    """A named set (`NAMED_SETS`) or a parameter TOML file for ``robot``, and a label that
    says which (the name, or the file's path)."""
    if str(spec) in NAMED_SETS:
        return NAMED_SETS[str(spec)].parameters(robot), str(spec)
    if not str(spec).endswith(".toml"):
        raise InputError(
            f"--params takes a parameter file (.toml) or a named set "
            f"({', '.join(NAMED_SETS)}), got {str(spec)!r}."
        )
    return read_parameters(spec, robot.n_joints), str(spec)


def fitted_emg_wave_speed(spec: str | Path) -> float | None:
    """The speed (BL per cycle) of the reconstructed EMG that the named set or parameter
    file ``spec`` was fitted with, None where it says none (the robot-test muscles; a file
    written before fits recorded it)."""
    if str(spec) in NAMED_SETS:
        named = NAMED_SETS[str(spec)]
        if named.file is None:
            return None
        with named.packaged_file() as path:
            return fitted_emg_wave_speed(path)
    data = tomlfile.load(spec)
    if "emg_wave_speed" not in data:
        return None
    speed = tomlfile.number(str(spec), "emg_wave_speed", data["emg_wave_speed"])
    try:
        return check_emg_wave_speed(speed)
    except InputError as error:
        raise InputError(f"{spec}: {error}") from None


def fitted_cpg(spec: str | Path) -> dict | None:
    """The CPG (a CPG file's table, `salamuscle.io.cpg_file`) that the parameter file
    ``spec`` was fitted with, its ``[cpg]`` table; None where it has none (a named set, a
    set fitted on the reconstructed EMG)."""
    if str(spec) in NAMED_SETS:
        return None
    data = tomlfile.load(spec)
    table = data.get("cpg")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise InputError(f"{spec}: cpg must be a table of a CPG file's keys ([cpg]).")
    return table


def read_parameters(path: str | Path, n_joints: int) -> MuscleParameters:
    """One set of muscle parameters from ``path`` for a robot of ``n_joints`` joints;
    an unknown or missing key, a wrong count or a bad value is refused in one sentence."""
    where = str(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(where, data, KEYS | OPTIONAL_KEYS | STIMULATION_KEYS, KEYS)
    arrays = {
        key: np.array([tomlfile.numbers(where, key, data[key], n_joints)])
        for key in ("f_max", "l_opt", "r", *sorted(OPTIONAL_KEYS))
        if key in data
    }
    lag = tomlfile.number(where, "time_lag", data["time_lag"])
    try:
        return MuscleParameters(time_lag=np.array([lag]), **arrays)
    except InputError as error:
        raise InputError(f"{where}: {error}") from None


def write_parameters(
    params: MuscleParameters,
    path: str | Path,
    set_index: int = 0,
    comment: str = "",
    emg_wave_speed: float | None = None,
    cpg: dict | None = None,
) -> Path:
    """Write set ``set_index`` of ``params`` in the format `read_parameters` reads, with the
    ``emg_wave_speed`` (BL per cycle) it was fitted with where given, and the ``cpg`` it
    was fitted with (numbers of a CPG file's keys) as its ``[cpg]`` table. Values are
    written with 17 significant digits, so they read back exactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def row(values) -> str:
        return "[" + ", ".join(f"{v:.17g}" for v in values) + "]"

    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [
        f"f_max = {row(params.f_max[set_index])}  # N",
        f"l_opt = {row(params.l_opt[set_index])}  # m",
        f"r = {row(params.r[set_index])}  # m",
        f"time_lag = {params.time_lag[set_index]:.17g}  # s",
    ]
    if params.select(set_index).has_tissue:
        lines += [
            f"tissue_stiffness = {row(params.tissue_stiffness[set_index])}  # N*m/rad",
            f"tissue_damping = {row(params.tissue_damping[set_index])}  # N*m*s/rad",
        ]
    if params.select(set_index).has_tendons:
        lines.append(f"tendon_ratio = {row(params.tendon_ratio[set_index])}")
    if params.has_fibre_types:
        lines.append(f"fast_fraction = {row(params.fast_fraction[set_index])}")
    if emg_wave_speed is not None:
        speed = check_emg_wave_speed(emg_wave_speed)
        lines.append(f"emg_wave_speed = {speed:.17g}  # BL per cycle, the fit's EMG")
    if cpg is not None:

        def entries(table: dict) -> list[str]:
            return [
                f"{key} = {row(value) if isinstance(value, list) else f'{float(value):.17g}'}"
                for key, value in table.items()
                if not isinstance(value, dict)
            ]

        lines += ["", "[cpg]  # the CPG the set was fitted with (a CPG file's keys)"]
        lines += entries(cpg)
        if "mapping" in cpg:
            lines += ["", "[cpg.mapping]  # its drive's laws, where the fit opened them"]
            lines += entries(cpg["mapping"])
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
