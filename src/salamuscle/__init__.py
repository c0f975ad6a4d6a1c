"""salamuscle: salamander swimming with virtual Hill-type muscles.

Units are SI throughout (m, kg, s, N, rad); body lengths (BL) and cycles appear only in
reference tables and reports. The package's layers, lowest first, are in
docs/architecture.md; the names a user needs are exported here.
"""

from salamuscle.base import simd

# Before any of the package's compiled functions is decorated: numba fixes its target then.
simd.configure()

from salamuscle.base.errors import InputError as InputError  # noqa: E402
from salamuscle.base.lazy import MovedModules, lazy_exports  # noqa: E402
from salamuscle.base.version import __version__ as __version__  # noqa: E402

# Module paths of release 0.1 that moved when the package was cut into layers: they keep
# working, with a DeprecationWarning, until the next release (CHANGELOG.md).
MOVED = {
    "salamuscle.errors": "salamuscle.base.errors",
    "salamuscle.validation": "salamuscle.base.validation",
    "salamuscle.vecmath": "salamuscle.base.vecmath",
    "salamuscle.simd": "salamuscle.base.simd",
    "salamuscle.exports": "salamuscle.base.lazy",
    "salamuscle.tomlfile": "salamuscle.base.tomlfile",
    **{
        f"salamuscle.{name}": f"salamuscle.model.{name}"
        for name in (
            "muscle",
            "tendon",
            "fibres",
            "joint",
            "energy",
            "emg",
            "water",
            "morphology",
            "wave",
            "target",
        )
    },
    "salamuscle.parameter_file": "salamuscle.io.parameter_file",
    "salamuscle.output_folder": "salamuscle.io.output_folder",
    "salamuscle.protocol": "salamuscle.fitting.defaults",
    "salamuscle.timing_study": "salamuscle.studies.timing",
    "salamuscle.robot.studies": "salamuscle.studies.robot",
    "salamuscle.report.robot_figures": "salamuscle.robot.figures",
}
MovedModules.install(MOVED)

# The user's nouns and verbs (docs/api.md), loaded when first used so that the command line
# starts fast. `simulate` is the exception: its module `salamuscle.simulate` shares its name,
# and a module once imported is bound to the package under that name, so the function is
# imported here, after its module.
from salamuscle.simulate import simulate as simulate  # noqa: E402

_EXPORTS = {
    "salamuscle.analysis": ("BatchAnalysis", "SwimAnalysis", "analyse"),
    "salamuscle.model.cpg": ("CPG", "DriveMapping"),
    "salamuscle.model.emg": ("ReconstructedEMG", "RecordedEMG", "Stimulation"),
    "salamuscle.fitting": (
        "FitConfig",
        "Objective",
        "RunStore",
        "export_parameters",
        "load_space",
        "run_fit",
        "thesis_space",
    ),
    "salamuscle.model.morphology": ("PRESETS", "Robot", "load_robot", "preset"),
    "salamuscle.plant": ("Plant", "PlantState"),
    "salamuscle.io.parameter_file": (
        "NAMED_SETS",
        "load_parameters",
        "read_parameters",
        "write_parameters",
    ),
    "salamuscle.model.parameters": ("JointLimits", "MuscleParameters"),
    "salamuscle.simulate": ("SimulationInputs", "Trajectory"),
    "salamuscle.swim": ("prepare_swim", "run_swim", "simulate_swim"),
    "salamuscle.model.target": ("Target", "target_for_robot", "target_from_csv", "thesis_target"),
    "salamuscle.studies.timing": ("run_timing_study",),
    "salamuscle.tracking": ("TrackingWarning", "run_kinematics"),
    "salamuscle.model.water": ("Water",),
    "salamuscle.model.wave": ("JointWave",),
}
__getattr__, __dir__, _lazy = lazy_exports(__name__, _EXPORTS, globals(), moved=MOVED)
__all__ = sorted(["InputError", "__version__", "simulate", *_lazy])
