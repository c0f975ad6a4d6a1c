"""Trajectories made by hand, with known kinematics, for the analysis and the objective."""

import numpy as np

from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.joint import rescaled_w
from salamuscle.model.parameters import JointLimits, MuscleParameters
from salamuscle.model.water import Water
from salamuscle.simulate import SimulationInputs, Trajectory


def trajectory(robot, time, joint_angles, points, frequency=1.0, ok=None):
    """A `Trajectory` of ``robot`` swimming on the reconstructed EMG at ``frequency`` Hz
    with the given ``joint_angles`` (P, T, n_joints_all) rad and ``points``
    (P, T, n_links + 1, 2) m at ``time`` (T,) s; no muscle records, no time on a stop."""
    n_sets, n_times, n_joints = joint_angles.shape
    na = robot.n_joints
    empty = np.zeros((n_sets, 0, na, 2))
    inputs = SimulationInputs(
        robot,
        MuscleParameters.uniform(na, n_sets=n_sets),
        ReconstructedEMG.for_robot(robot, frequency=frequency),
        "muscle",
        None,
        Water(),
        float(time[-1]),
        float(time[1] - time[0]),
        "bdf2",
        rescaled_w(),
        "analytic",
        "exact",
        None,
        JointLimits(),
    )
    return Trajectory(
        time=time,
        head_pose=np.zeros((n_sets, n_times, 3)),
        head_velocity=np.zeros((n_sets, n_times, 3)),
        joint_angles=joint_angles,
        joint_velocities=np.zeros_like(joint_angles),
        points=points,
        stimulation=empty,
        activation=empty,
        muscle_length=empty,
        muscle_velocity=empty,
        muscle_force=empty,
        joint_torque=np.zeros_like(joint_angles),
        energy_rate=empty,
        energy=np.ones((n_sets, na, 2)),
        stop_time=np.zeros((n_sets, n_joints)),
        angle_range=np.stack([joint_angles.min(axis=1), joint_angles.max(axis=1)], axis=-1),
        ok=np.ones(n_sets, dtype=bool) if ok is None else ok,
        step_oscillation=np.zeros(n_sets),
        inputs=inputs,
    )
