"""What series-elastic tendons (`salamuscle.model.tendon`) change: the shipped fit swum for 10 s
with each tendon ratio, the largest joint-angle difference from the rigid muscle and the
amplitude ratio at the last body joint (the rigid limit), the kinematic error, the
muscles' metabolic energy and the elastic energy the tendons store and give back, per
cycle over the last 5 s. What tendons cost the engine is in benchmarks/engine_options.py.

    python benchmarks/tendon_ratios.py
"""

import numpy as np

from salamuscle.analysis import analyse
from salamuscle.io.parameter_file import default_set
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.simulate import simulate

DURATION = 10.0
TRANSIENT = 5.0
RATIOS = (0.0, 0.001, 0.01, 0.1, 0.3, 1.0)


def ratio_sweep() -> list[tuple[str, ...]]:
    """One row per tendon ratio on the shipped fit."""
    robot = morphology.preset("salamander")
    fit = default_set(robot, 1.0).parameters(robot)
    n, na = len(RATIOS), robot.n_joints
    params = MuscleParameters(
        np.repeat(fit.f_max, n, 0),
        np.repeat(fit.l_opt, n, 0),
        np.repeat(fit.r, n, 0),
        np.repeat(fit.time_lag, n, 0),
        tendon_ratio=np.repeat(np.array(RATIOS)[:, None], na, 1),
    )
    traj = simulate(robot, params, duration=DURATION)
    late = traj.time >= TRANSIENT
    cycles = DURATION - TRANSIENT  # at 1 Hz
    theta = traj.joint_angles[:, late, :na]
    rows = []
    for p, ratio in enumerate(RATIOS):
        result = analyse(traj.select(p), target=thesis_target(), transient=TRANSIENT)[0]
        rows.append(
            (
                f"{ratio:g}",
                f"{np.abs(theta[p] - theta[0]).max():.4f}",
                f"{result.amplitude_rad[-1] / analyse(traj.select(0))[0].amplitude_rad[-1]:.3f}",
                f"{result.error:.3f}",
                f"{result.energy_j.sum() / cycles:.2f}",
                f"{result.tendon_energy_j.sum() / cycles:.3f}",
                f"{np.abs(traj.muscle_force[p]).max():.0f}",
            )
        )
    return rows


def main() -> None:
    print(f"Shipped fit, {DURATION:g} s, over the last {DURATION - TRANSIENT:g} s, per cycle:")
    header = (
        "ratio", "max |dtheta| rad", "amp 8 / rigid", "error", "metabolic J",
        "tendon J", "max F N",
    )  # fmt: skip
    print("  " + " | ".join(header))
    for row in ratio_sweep():
        print("  " + " | ".join(row))


if __name__ == "__main__":
    main()
