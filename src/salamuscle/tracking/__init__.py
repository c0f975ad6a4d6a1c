"""From tracked X-ray points to the salamander's median swimming kinematics (thesis 2.1-2.2):
importers, calibration, segmentation, signals, statistics across trials.

The names a user needs are exported here (loaded when first used): `run_kinematics` (the
whole pipeline over a trial sheet), `analyse_trial` (one trial), the readers
(`read_tracks`, `read_view`, `merge_views`, `read_point_map`, `apply_point_map`,
`read_calibration`, `read_trial_sheet`), `Tracks`, `TrackingWarning` and
`synthetic.write_trials` (a data set with known answers).
"""

from salamuscle.base.lazy import lazy_exports

_EXPORTS = {
    "salamuscle.tracking.pipeline": ("KinematicsResult", "run_kinematics"),
    "salamuscle.tracking.trial": ("TrialKinematics", "analyse_trial"),
    "salamuscle.tracking.formats": (
        "apply_point_map",
        "merge_views",
        "read_point_map",
        "read_tracks",
        "read_view",
    ),
    "salamuscle.tracking.calibration": ("Calibration", "read_calibration"),
    "salamuscle.tracking.trials": ("Summary", "TrialEntry", "read_trial_sheet", "summarise"),
    "salamuscle.tracking.tracks": ("TrackingWarning", "Tracks"),
    "salamuscle.tracking.signals": ("SMOOTHING_METHODS", "check_smoothing"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, globals())
