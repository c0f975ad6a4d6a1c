"""Engine throughput against MuJoCo doing the same work as far as MuJoCo can.

salamuscle: P = 200 parameter sets, the salamander robot with its tail, Hill muscles driven
by the reconstructed EMG at 1 Hz, water (drag and added mass), 10 s at the default step.

MuJoCo (same process, same machine): the same chain (19 bodies, the same masses and
inertias, the tail springs), MuJoCo's native muscle actuators (two per joint on
fixed-length tendons, driven by the same stimulation), its ellipsoid fluid model, the
implicitfast integrator, `mujoco.rollout` with 2 threads over 200 copies. MuJoCo's step is
the largest of `MUJOCO_STEPS` for which a copy runs the whole duration without diverging
(none larger than salamuscle's is offered). At that step (0.1-0.2 ms)
its joint amplitudes agree with its own 25 us run to 0.3 %; at 2 and 0.5 ms its state
turns infinite within the first second.

The last line is exactly:
sim_seconds_per_wall_second=X mujoco_sim_seconds_per_wall_second=Y ratio=Z

    python benchmarks/engine_throughput.py [--sets 200] [--duration 10] [--dt 0.002]
        [--integrator bdf2|extrapolated|euler] [--mujoco-sets 8] [--mujoco-duration 1]
        [--repeats 3]

Each side is timed ``--repeats`` times and its fastest run counts: this machine's speed
varies by up to a factor of two within minutes (other jobs on the host), and the fastest
run is the one least disturbed.

MuJoCo needs about 0.1 ms steps here and about 0.1 ms of CPU per step, so it is timed on
8 copies for 1 s by default (a rate per copy, which does not depend on the batch size;
the full 200 x 10 s would take about 15 minutes).
"""

import argparse
import math
import time

import numpy as np

from salamuscle.model import morphology
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import VACUUM
from salamuscle.simulate import (
    DEFAULT_DT,
    DEFAULT_INTEGRATOR,
    INTEGRATORS,
    pack_joints,
    pack_links,
    simulate,
)

# MuJoCo's candidate steps, largest first: the tail springs on plates of a few grams are
# explicit in MuJoCo, so it needs a small one.
MUJOCO_STEPS = (2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
CHUNK_STEPS = 1000


def salamuscle_rate(
    n_sets: int, duration: float, dt: float, integrator: str, repeats: int
) -> float:
    robot = morphology.preset("salamander")
    params = MuscleParameters.uniform(robot.n_joints, n_sets=n_sets)
    simulate(robot, MuscleParameters.uniform(robot.n_joints, n_sets=2), duration=0.1)  # compile
    wall = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        traj = simulate(
            robot,
            params,
            duration=duration,
            dt=dt,
            integrator=integrator,
            record_muscles=False,
            energy_model=None,
        )
        wall = min(wall, time.perf_counter() - start)
        assert traj.ok.all()
    return n_sets * duration / wall


def mujoco_xml(robot, timestep: float) -> str:
    links = pack_links(robot, VACUUM)
    joints = pack_joints(robot)
    n = links.shape[0]
    body = ""
    for i in range(n - 1, -1, -1):
        length, mass, inertia = links[i, 0], links[i, 2], links[i, 4]
        width = robot.modules[i].width if i < len(robot.modules) else 0.001
        height = robot.modules[i].height if i < len(robot.modules) else 0.059
        geom = (
            f'<geom type="box" size="{length / 2} {width / 2} {height / 2}" '
            f'pos="{-length / 2} 0 0" mass="{mass}" fluidshape="ellipsoid"/>'
        )
        inertial = (
            f'<inertial pos="{-length / 2} 0 0" mass="{mass}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>'
        )
        if i == 0:
            joint = (
                '<joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" '
                'axis="0 1 0"/><joint name="yaw" type="hinge" axis="0 0 1"/>'
            )
            pos = "0 0 0"
        else:
            joint = (
                f'<joint name="j{i}" type="hinge" axis="0 0 -1" '
                f'stiffness="{joints[i - 1, 0]}" range="-1.5708 1.5708" limited="true"/>'
            )
            pos = f"{-links[i - 1, 0]} 0 0"
        body = f'<body pos="{pos}">{joint}{inertial}{geom}{body}</body>'
    tendons = ""
    actuators = ""
    for j in range(1, robot.n_joints + 1):
        for side, coef in (("left", -0.0475), ("right", 0.0475)):
            tendons += f'<fixed name="{side}{j}"><joint joint="j{j}" coef="{coef}"/></fixed>'
            actuators += (
                f'<muscle name="{side}{j}" tendon="{side}{j}" force="30" '
                'lengthrange="-0.07 0.07" range="0.5 1.6" timeconst="0.01 0.05"/>'
            )
    return (
        f'<mujoco><option timestep="{timestep}" gravity="0 0 0" density="1000" '
        f'viscosity="0.0009" integrator="implicitfast"><flag contact="disable"/></option>'
        f"<worldbody>{body}</worldbody><tendon>{tendons}</tendon>"
        f"<actuator>{actuators}</actuator></mujoco>"
    )


def _stable(mujoco, model, duration: float, ctrl: np.ndarray) -> bool:
    """One copy ran the whole duration without being reset for divergence, finite and
    unfolded."""
    data = mujoco.MjData(model)
    for k in range(ctrl.shape[0]):
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
    # MuJoCo resets a diverging simulation (clearing its warnings), so check the clock too.
    reached_end = abs(data.time - ctrl.shape[0] * model.opt.timestep) < 0.5 * model.opt.timestep
    finite = np.all(np.isfinite(data.qpos)) and np.all(np.abs(data.qpos[3:]) < np.pi)
    return bool(reached_end and finite)


def mujoco_rate(n_sets: int, duration: float, repeats: int) -> tuple[float, float]:
    import mujoco
    from mujoco import rollout

    mujoco.set_mju_user_warning(lambda message: None)  # instability is checked below
    robot = morphology.preset("salamander")
    pattern = ReconstructedEMG.for_robot(robot)
    for timestep in MUJOCO_STEPS:
        model = mujoco.MjModel.from_xml_string(mujoco_xml(robot, timestep))
        n_steps = round(duration / timestep)
        u = pattern.at(np.arange(n_steps) * timestep).reshape(n_steps, -1)
        if not _stable(mujoco, model, duration, u):
            continue
        data = [mujoco.MjData(model) for _ in range(2)]
        size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        best = math.inf
        with rollout.Rollout(nthread=2) as runner:
            for _ in range(repeats):
                state = np.zeros((n_sets, size))
                wall = 0.0
                # Chunks keep the per-copy control arrays small; each starts where the last
                # ended.
                for first in range(0, n_steps, CHUNK_STEPS):
                    chunk = u[first : first + CHUNK_STEPS]
                    ctrl = np.ascontiguousarray(np.broadcast_to(chunk, (n_sets, *chunk.shape)))
                    start = time.perf_counter()
                    states, _ = runner.rollout([model] * n_sets, data, state, ctrl)
                    wall += time.perf_counter() - start
                    state = np.ascontiguousarray(states[:, -1])
                best = min(best, wall)
        return n_sets * duration / best, timestep
    return float("nan"), float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=200)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, help="salamuscle's step (s)")
    parser.add_argument("--integrator", default=DEFAULT_INTEGRATOR, choices=tuple(INTEGRATORS))
    parser.add_argument("--mujoco-sets", type=int, default=8)
    parser.add_argument("--mujoco-duration", type=float, default=1.0)
    parser.add_argument(
        "--repeats", type=int, default=3, help="timed runs of each; the fastest counts"
    )
    args = parser.parse_args()
    x = salamuscle_rate(args.sets, args.duration, args.dt, args.integrator, args.repeats)
    y, mj_step = mujoco_rate(args.mujoco_sets, args.mujoco_duration, args.repeats)
    print(
        f"salamuscle: {args.integrator}, step {args.dt * 1e3:g} ms, {args.sets} sets x "
        f"{args.duration:g} s; MuJoCo: step {mj_step * 1e3:g} ms, implicitfast, 2 threads, "
        f"{args.mujoco_sets} copies x {args.mujoco_duration:g} s; best of {args.repeats}"
    )
    print(
        f"sim_seconds_per_wall_second={x:.0f} mujoco_sim_seconds_per_wall_second={y:.3g} "
        f"ratio={x / y:.0f}"
    )


if __name__ == "__main__":
    main()
