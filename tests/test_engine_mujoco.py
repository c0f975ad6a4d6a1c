"""The engine's multibody dynamics against MuJoCo on the same chain, in vacuum."""

import mujoco
import numpy as np
import pytest
from mujoco_chain import chain_xml

from salamuscle import engine
from salamuscle.model import morphology
from salamuscle.model.parameters import JointLimits, MuscleParameters
from salamuscle.model.water import VACUUM
from salamuscle.simulate import pack_links, simulate


@pytest.mark.parametrize("preset", ["salamander", "realistic-30"])
def test_accelerations_match_mujoco_at_random_states(preset):
    links = pack_links(morphology.preset(preset), VACUUM)
    model = mujoco.MjModel.from_xml_string(chain_xml(links))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    n = links.shape[0]
    for _ in range(20):
        q = np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, n - 1)])
        qd = np.concatenate([rng.normal(size=3), rng.normal(0, 3, n - 1)])
        tau = rng.normal(0, 0.05, n - 1)
        data.qpos[:] = q
        data.qvel[:] = qd
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[3:] = tau
        mujoco.mj_forward(model, data)
        ours = engine.generalized_accelerations(links, q, qd, tau)
        scale = np.max(np.abs(data.qacc))
        assert np.max(np.abs(ours - data.qacc)) <= 1e-8 * scale


def test_one_second_from_a_bent_moving_state_matches_mujoco():
    robot = morphology.preset("salamander", tail=False)
    links = pack_links(robot, VACUUM)
    rng = np.random.default_rng(3)
    theta0 = rng.uniform(-0.5, 0.5, robot.n_joints)
    thetad0 = rng.normal(0, 1.0, robot.n_joints)
    head0 = np.array([0.05, -0.02, 0.3])
    traj = simulate(
        robot,
        MuscleParameters.uniform(robot.n_joints, f_max=0.0),
        duration=1.0,
        dt=1e-4,
        water=VACUUM,
        initial_angles=theta0,
        initial_velocities=thetad0,
        initial_head_velocity=head0,
        joint_limits=JointLimits(angle=3.1),
        energy_model=None,
        record_interval=1.0,
    )
    model = mujoco.MjModel.from_xml_string(chain_xml(links, timestep=1e-4))
    data = mujoco.MjData(model)
    data.qpos[3:] = theta0
    data.qvel[:3] = head0
    data.qvel[3:] = thetad0
    for _ in range(10_000):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(traj.joint_angles[0, -1], data.qpos[3:], atol=1e-3)
    np.testing.assert_allclose(traj.head_pose[0, -1], data.qpos[:3], atol=1e-3)
