"""The engine's water against an independent model (issue 14, part 2): accelerations with
drag, anisotropic added mass and the reactive tail force checked against the Lagrangian
oracle of `lagrange_oracle` on random states (free joints, prescribed joints, muscle
torques). The ideal-fluid and zero-inertia checks of the same issue are in
test_engine_physics.py; docs/water-checks.md gives the tolerances' reasons and the
mutation runs that show these tests fail on a flipped sign."""

from dataclasses import replace

import lagrange_oracle as oracle
import mujoco
import numpy as np
import pytest
from mujoco_chain import chain_xml

from salamuscle.engine import dynamics, generalized_accelerations
from salamuscle.model import joint, morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import VACUUM, Water
from salamuscle.simulate import pack_links

ROBOT = morphology.salamander()  # head, 8 modules, 10 tail plates: 19 links, 18 joints
WATER = Water(reactive=1.0)  # default drag and added mass, Lighthill's tail force in full
LINKS = pack_links(ROBOT, WATER)
N_JOINTS = LINKS.shape[0] - 1
# The comparisons allow |ours - oracle| <= RTOL |oracle| + FLOOR max|oracle|. The oracle's
# fourth-order differences (step 2.5e-4) and the two sides' rounding stay below 0.3 % of
# that at these states; a wrong sign moves components by 0.09 to 700 times themselves
# (docs/water-checks.md). The floor matters only for components that are nearly zero,
# small beside the light tail plates' 1e4-1e5 rad/s^2.
RTOL = 1e-6
FLOOR = 1e-9
# Worst error of the engine's 3-point Gauss rule on a link where v_n changes sign: force
# and moment (about the front end) over lam_n v^2 and lam_n L v^2, v the larger |v_n| of the
# link's two ends (the worst root position; `test_three_point_rule_error_bound`).
RULE_FORCE_ERROR, RULE_MOMENT_ERROR = 0.0092, 0.0073


def chain(links: np.ndarray) -> oracle.Chain:
    """The oracle's description of the engine's link table."""
    return oracle.Chain(
        length=links[:, dynamics.LINK_LENGTH],
        com=links[:, dynamics.LINK_COM],
        mass_x=links[:, dynamics.LINK_MASS_X],
        mass_y=links[:, dynamics.LINK_MASS_Y],
        inertia=links[:, dynamics.LINK_INERTIA],
        drag_n=links[:, dynamics.LINK_DRAG_N],
        drag_t=links[:, dynamics.LINK_DRAG_T],
        reactive=float(links[-1, dynamics.LINK_REACTIVE]),
    )


CHAIN = chain(LINKS)


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A bent, moving swimmer: joint angles up to 0.6 rad, joint rates ~2 rad/s, the head
    anywhere, heading anywhere, moving at ~0.3 m/s and turning at ~1 rad/s."""
    q = np.concatenate(
        [rng.normal(0, 1, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-0.6, 0.6, N_JOINTS)]
    )
    qd = np.concatenate([rng.normal(0, 0.3, 2), rng.normal(0, 1, 1), rng.normal(0, 2, N_JOINTS)])
    return q, qd


def sign_changes(q: np.ndarray, qd: np.ndarray) -> int:
    """Links along which v_n changes sign (where the engine's 3-point rule is not exact)."""
    ends = oracle.normal_velocity_at_ends(CHAIN, q, qd)
    return int(np.sum(ends[:, 0] * ends[:, 1] < 0))


def states(seed: int, count: int, exact: bool = True):
    """``count`` random states in which v_n keeps its sign along every link (``exact``) or
    changes it along at least one: the first ones a seeded generator draws."""
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        q, qd = random_state(rng)
        if (sign_changes(q, qd) == 0) == exact:
            found.append((q, qd, rng))
    return found


def assert_close(ours: np.ndarray, truth: np.ndarray, rtol: float = RTOL) -> None:
    np.testing.assert_allclose(ours, truth, rtol=rtol, atol=FLOOR * np.max(np.abs(truth)))


def test_oracle_matches_mujoco_in_vacuum():
    # The oracle's mechanics against a third formulation (isotropic mass in vacuum, where
    # MuJoCo's chain applies): so that a disagreement below can be placed on the engine.
    links = pack_links(ROBOT, VACUUM)
    model = mujoco.MjModel.from_xml_string(chain_xml(links))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(11)
    for _ in range(2):
        q, qd = random_state(rng)
        tau = rng.normal(0, 0.01, N_JOINTS)
        data.qpos[:], data.qvel[:] = q, qd
        data.qfrc_applied[:] = np.concatenate([np.zeros(3), tau])
        mujoco.mj_forward(model, data)
        assert_close(oracle.solve(chain(links), q, qd, tau).qdd, data.qacc)


def test_each_water_term_moves_the_accelerations_far_beyond_the_tolerance():
    # The comparisons below can only fail if the terms they check matter at these states.
    ((q, qd, rng),) = states(1, 1)
    tau = rng.normal(0, 0.01, N_JOINTS)
    full = oracle.solve(CHAIN, q, qd, tau).qdd
    without = {
        "normal drag": replace(CHAIN, drag_n=0 * CHAIN.drag_n),
        "tangential drag": replace(CHAIN, drag_t=0 * CHAIN.drag_t),
        "added mass": replace(CHAIN, mass_y=CHAIN.mass_x.copy()),
        "reactive force": replace(CHAIN, reactive=0.0),
    }
    for term, reduced in without.items():
        change = np.abs(oracle.solve(reduced, q, qd, tau).qdd - full) / np.abs(full)
        assert change.max() > 1e3 * RTOL, term


def test_free_joints_match_the_oracle_with_drag_added_mass_and_reactive_force():
    # States where v_n keeps its sign along every link: there the engine's 3-point rule
    # integrates the quadratic drag exactly, and the oracle integrates it exactly too.
    for q, qd, rng in states(2, 6):
        tau = rng.normal(0, 0.02, N_JOINTS)
        assert_close(
            generalized_accelerations(LINKS, q, qd, tau), oracle.solve(CHAIN, q, qd, tau).qdd
        )


@pytest.mark.parametrize("which", ["actuated", "random"])
def test_prescribed_joints_match_the_oracle(which):
    # The hybrid dynamics of the prescribed mode: the actuated joints (or a random half of
    # all joints) follow given accelerations; the head and the other joints are solved and
    # the prescribed joints report the torque their motion needs.
    for q, qd, rng in states(3 if which == "actuated" else 4, 3):
        if which == "actuated":
            fixed = np.arange(N_JOINTS) < ROBOT.n_joints
        else:
            fixed = rng.random(N_JOINTS) < 0.5
        qdd_fixed = rng.normal(0, 20, N_JOINTS)
        tau = rng.normal(0, 0.02, N_JOINTS)
        ours, torque = generalized_accelerations(
            LINKS, q, qd, tau, prescribed=fixed, qdd_prescribed=qdd_fixed, return_torque=True
        )
        truth = oracle.solve(CHAIN, q, qd, tau, prescribed=fixed, qdd_prescribed=qdd_fixed)
        np.testing.assert_array_equal(ours[3:][fixed], qdd_fixed[fixed])
        assert_close(ours, truth.qdd)
        assert_close(torque[fixed], truth.torque[fixed])
        np.testing.assert_array_equal(torque[~fixed], tau[~fixed])


def test_muscle_and_spring_torques_match_the_oracle():
    # The actuated joints driven by their two Hill muscles at random activations (the
    # public joint-torque function, the thesis' robot parameters), the tail by its springs.
    params = MuscleParameters.uniform(ROBOT.n_joints)
    stiffness = np.array(ROBOT.tail.stiffness)
    na = ROBOT.n_joints
    for q, qd, rng in states(5, 3):
        theta, theta_dot = q[3 : 3 + na], qd[3 : 3 + na]
        muscles = joint.muscle_joint_torque(
            theta,
            theta_dot,
            rng.random(na),
            rng.random(na),
            params.f_max[0],
            params.l_opt[0],
            params.r[0],
            ROBOT.segment_lengths,
            joint.rescaled_w(),
        )
        tau = np.concatenate([muscles, -stiffness * q[3 + na :]])
        assert np.abs(muscles).max() > 0.1  # N*m: the muscles do act
        assert_close(
            generalized_accelerations(LINKS, q, qd, tau), oracle.solve(CHAIN, q, qd, tau).qdd
        )


def test_three_point_rule_where_vn_changes_sign():
    # Where v_n changes sign along a link, the engine's rule is not exact. The engine then
    # still matches the oracle using the same rule, and the exact model differs from it by
    # no more than the rule's worst error on each such link, mapped by its Jacobians.
    for q, qd, rng in states(6, 3, exact=False):
        tau = rng.normal(0, 0.02, N_JOINTS)
        ours = generalized_accelerations(LINKS, q, qd, tau)
        assert_close(ours, oracle.solve(CHAIN, q, qd, tau, rule="gauss3").qdd)
        drag_only = replace(CHAIN, drag_t=0 * CHAIN.drag_t, reactive=0.0)
        difference = oracle.water_force(drag_only, q, qd, "gauss3") - oracle.water_force(
            drag_only, q, qd, "exact"
        )
        ends = oracle.normal_velocity_at_ends(CHAIN, q, qd)
        crossing = np.flatnonzero(ends[:, 0] * ends[:, 1] < 0)
        links = np.arange(CHAIN.n)
        _, front = oracle.point_kinematics(CHAIN, q, qd, links, 0 * CHAIN.length)
        _, normal = oracle.axes(q, links)
        turn = oracle.directional(oracle.headings, q, np.eye(q.size)).T  # dphi_i/dq
        bound = np.zeros(q.size)
        for i in crossing:
            v2 = np.max(ends[i] ** 2) * CHAIN.drag_n[i]
            bound += np.abs(normal[i] @ front[i]) * RULE_FORCE_ERROR * v2
            bound += np.abs(turn[i]) * RULE_MOMENT_ERROR * CHAIN.length[i] * v2
        assert np.all(np.abs(difference) <= bound + 1e-12)
        assert np.abs(difference).max() > 0.0  # the rule's error is there to bound
    # The oracle's "exact" rule (8 nodes on each side of the root) against adaptive quadrature.
    i = crossing[0]
    alone = replace(drag_only, drag_n=np.where(links == i, CHAIN.drag_n, 0.0))
    adaptive = oracle.normal_drag_force(CHAIN, q, qd, i)
    np.testing.assert_allclose(
        oracle.water_force(alone, q, qd, "exact"),
        adaptive,
        rtol=1e-12,
        atol=1e-14 * np.abs(adaptive).max(),
    )


def test_three_point_rule_error_bound():
    # The constants above: the rule's error for v_n |v_n|, v_n = a + (b - a) x on [0, 1],
    # max(|a|, |b|) = 1, over where the root lies (exact integrals of the two pieces).
    nodes, weights = oracle.GAUSS3
    worst = np.zeros(2)
    for a, b in [(1.0, -r) for r in np.linspace(1e-3, 1, 400)] + [
        (-r, 1.0) for r in np.linspace(1e-3, 1, 400)
    ]:
        root = a / (a - b)
        # On [0, root] v_n = (a - b)(root - x) keeps the sign of a; its square's integrals.
        f = a * abs(a) * root / 3 + b * abs(b) * (1 - root) / 3
        m = a * abs(a) * root**2 / 12 + b * abs(b) * (1 - root) * (3 + root) / 12
        v = a + (b - a) * nodes
        rule = np.array([weights @ (v * np.abs(v)), weights @ (nodes * v * np.abs(v))])
        worst = np.maximum(worst, np.abs(rule - [f, m]))
    assert worst[0] <= RULE_FORCE_ERROR and worst[1] <= RULE_MOMENT_ERROR
    assert worst[0] > 0.9 * RULE_FORCE_ERROR and worst[1] > 0.9 * RULE_MOMENT_ERROR
