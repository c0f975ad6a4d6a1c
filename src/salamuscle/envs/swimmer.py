"""The robot swimming in water as a Gymnasium environment, one copy (`SwimEnv`) or many in
one batched engine call per step (`SwimVectorEnv`).

Both step the same core (`SwimmerBatch`): the engine's muscle mode at BDF2 steps of
``dt`` (default the robot's, `salamuscle.simulate.default_step`: a swim's 2 ms on the
salamander), ``control_period`` s per environment step (default 20 ms, 10 engine steps),
the muscles driven by the action held over the period:

- ``control="muscles"``: the stimulation of every muscle, (2 n_actuated,) in [0, 1],
  ordered joint by joint, left then right;
- ``control="cpg"``: the CPG's drive and turning (`salamuscle.model.cpg`), whose chain
  (locked to the reconstructed EMG, with the set's feedback gains) makes the bursts.

Observation (float32): every joint's angle (rad) and rate (rad/s), actuated joints first;
the head's velocity in its own frame (forward, lateral; BL/s) and its heading rate
(rad/s); the cosine and sine of its heading (rad, 0 along +x where every episode starts);
with ``observe_muscles``, each muscle's length over its straight length (the stretch the
CPG's feedback uses, plus 1).

Reward: the snout tip's progress along +x over the period (BL/s) minus ``energy_weight``
times the muscles' metabolic power per body mass (W/kg, `salamuscle.model.energy`'s
Umberger 2010 model, the engine's); with a weight of 0 the engine computes no metabolic
rates, and ``info["metabolic_power_w"]`` is 0.

An episode ends (terminated) when the body's state stops being finite, or when a joint has
stayed beyond its mechanical stop for ``stop_hold`` s in a row; the registration truncates
it after ``max_episode_steps`` steps (default 500: 10 s).

Each engine call starts its integrator afresh (its first step an Euler step), as
`salamuscle.Plant`'s; the state carried from step to step is the body's, the muscles'
activations and the CPG's oscillators.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.engine.batch import TORQUE_SWITCH
from salamuscle.envs.outcome import first_outside, observe, period_outcome, take_state
from salamuscle.io.parameter_file import default_set, load_parameters
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG, node_tables
from salamuscle.model.joint import muscle_lengths
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import Water
from salamuscle.simulate import default_step, simulate_inputs_for_muscles, still_start

CONTROLS = ("muscles", "cpg")
CONTROL_PERIOD = 0.02  # s: 50 Hz, a robot's control loop
ENERGY_WEIGHT = 0.01  # BL/s per W/kg
STOP_HOLD = 0.5  # s
START_SPREAD = 0.05  # rad: the initial joint angles are uniform in +- this
TURNING_RANGE = 4.0


class SwimmerBatch:
    """``n`` copies of the swimmer, stepped together: the state and the one engine call
    `SwimEnv` and `SwimVectorEnv` share (see the module for the settings)."""

    def __init__(
        self,
        n: int,
        robot: Robot | str = "salamander",
        params: MuscleParameters | str | None = None,
        *,
        control: str = "muscles",
        control_period: float = CONTROL_PERIOD,
        dt: float | None = None,
        water: Water | None = None,
        energy_weight: float = ENERGY_WEIGHT,
        stop_hold: float = STOP_HOLD,
        observe_muscles: bool = False,
        cpg: CPG | None = None,
    ) -> None:
        if control not in CONTROLS:
            raise InputError(f"control must be one of {', '.join(CONTROLS)}, got {control!r}.")
        self.robot = morphology.load_robot(robot) if isinstance(robot, str) else robot
        if params is None:
            params = default_set(self.robot, 1.0).parameters(self.robot)
        elif isinstance(params, str):
            params = load_parameters(params, self.robot)[0]
        if params.n_sets != 1:
            raise InputError(f"the swimmer takes one parameter set, got {params.n_sets}.")
        self.control = control
        dt = default_step(self.robot) if dt is None else dt
        self.dt = float(validation.positive("dt", dt, " s"))
        self.energy_weight = float(validation.at_least("energy weight", energy_weight, 0.0))
        period = float(validation.positive("control period", control_period, " s"))
        self.steps = max(1, round(period / self.dt))
        self.period = self.steps * self.dt
        self.stop_hold = float(validation.positive("stop hold", stop_hold, " s"))
        self.observe_muscles = bool(observe_muscles)
        self.cpg = None
        if control == "cpg":
            self.cpg = CPG.for_robot(self.robot, 1.0) if cpg is None else cpg
        self.n = int(n)
        sets = params.select(np.zeros(self.n, dtype=int))
        # Without an energy term the engine computes no metabolic rates (they cost 46 %).
        self.call, self.q, self.v, packed = simulate_inputs_for_muscles(
            self.robot,
            sets,
            self.cpg,
            water=water,
            dt=self.dt,
            energy_model="umberger2010" if self.energy_weight > 0 else None,
        )
        self._packed = packed
        self.body_length = self.robot.reference_length
        self.mass = self.robot.mass
        na, nj = self.robot.n_joints, self.call.joints.shape[0]
        self.n_actuated, self.n_joints = na, nj
        self.a = np.zeros((self.n, na, 2))
        self.osc = packed.state.copy()
        self.stop_run = np.zeros((self.n, nj))
        self._torque_in = np.zeros((self.n, na, 4))
        self._torque_in[:, :, TORQUE_SWITCH] = np.inf
        self._held = np.zeros((self.n, na, 2))
        self._stretch = np.ones((self.n, na, 2))
        self._no_stretch = np.zeros((self.n, 0))
        self._records: dict[str, np.ndarray] | None = None  # the last call's, written over
        self._r = params.r[0]
        self.observation_size = 2 * nj + 5 + (2 * na if observe_muscles else 0)
        self._box = self._action_box()
        # Each copy's feedback (n, N, 3: sigma, rho, lead), the CPG's unless set.
        self.feedback = np.zeros((self.n, 2 * na, 3))
        if self.cpg is not None:
            self.feedback[:] = self.cpg.node_table()[None, :, 2:5]

    def action_space(self) -> spaces.Box:
        """The action of one copy."""
        return self._box

    def _action_box(self) -> spaces.Box:
        if self.control == "muscles":
            return spaces.Box(0.0, 1.0, (2 * self.n_actuated,), np.float32)
        low = self.cpg.mapping.low
        high = self.cpg.mapping.high
        return spaces.Box(
            np.array([low, -TURNING_RANGE], np.float32),
            np.array([high, TURNING_RANGE], np.float32),
            dtype=np.float32,
        )

    def observation_space(self) -> spaces.Box:
        """The observation of one copy."""
        return spaces.Box(-np.inf, np.inf, (self.observation_size,), np.float32)

    def reset(self, index: np.ndarray, rng: list[np.random.Generator]) -> None:
        """Copies ``index`` back to their start: straight but for joint angles drawn from
        their generators ``rng`` (one per copy), at rest in still water, muscles off, the
        CPG locked at its start."""
        for i, g in zip(index, rng, strict=True):
            angles = np.zeros(self.n_joints)
            angles[: self.n_actuated] = g.uniform(-START_SPREAD, START_SPREAD, self.n_actuated)
            q0, v0 = still_start(self.call.links, self.n_actuated, angles)
            self.q[i], self.v[i] = q0[0], v0[0]
            self.a[i] = 0.0
            self.osc[i] = self._packed.state[i]
            self.stop_run[i] = 0.0
            self._stretch[i] = 1.0

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every copy one control period under ``actions`` (n, action size):
        observations, rewards, terminations and what the step measured."""
        actions = np.asarray(actions, dtype=float)
        box = self._box
        if actions.shape != (self.n, box.shape[0]):
            raise InputError(
                f"actions must be ({self.n}, {box.shape[0]}), got shape {actions.shape}."
            )
        i, k = first_outside(actions, box.low, box.high)
        if i >= 0:
            raise InputError(
                f"action {k} of copy {i} is {actions[i, k]:g}, outside its box "
                f"[{box.low[k]:g}, {box.high[k]:g}]."
            )
        if self.control == "muscles":
            self._held[:] = actions.reshape(self.n, self.n_actuated, 2)
        else:
            nodes = node_tables(self.cpg, actions[:, 0], actions[:, 1])
            nodes[:, :, 2:5] = self.feedback
            self.call.cpg_nodes[:] = nodes
        x_before = self.q[:, 0].copy()
        out = self.call.run(
            self.q,
            self.v,
            self.a,
            self._torque_in,
            self.steps,
            self.steps,
            False,
            False,
            cpg_state=self.osc if self.control == "cpg" else None,
            held_stimulation=self._held if self.control == "muscles" else None,
            out=self._records,
        )
        self._records = out
        take_state(out["base"], out["base_vel"], out["theta"], out["thetad"], self.q, self.v)
        # self.a holds the activations at the end: the engine leaves them there
        if self.observe_muscles:
            d = self.robot.segment_lengths
            # a copy that blew up has no angle: it reads straight until it is reset
            theta = np.nan_to_num(np.clip(self.q[:, 3 : 3 + self.n_actuated], -3.0, 3.0))
            left, right = muscle_lengths(theta, d, self._r)
            self._stretch = np.stack([left / d, right / d], axis=-1)
        rewards, terminated = np.empty(self.n), np.empty(self.n, dtype=bool)
        speed, power = np.empty(self.n), np.empty(self.n)
        held_stop = np.empty(self.n, dtype=bool)
        period_outcome(
            self.q,
            x_before,
            out["energy"],
            out["ok"],
            out["stop_time"],
            self.stop_run,
            self.period,
            self.dt,
            self.stop_hold,
            self.body_length,
            self.mass,
            self.energy_weight,
            rewards,
            terminated,
            speed,
            power,
            held_stop,
        )
        info = {"speed_bl_per_s": speed, "metabolic_power_w": power, "stop_held": held_stop}
        return self.observations(), rewards, terminated, info

    def observations(self) -> np.ndarray:
        """The copies' observations (n, size), float32."""
        obs = np.empty((self.n, self.observation_size), dtype=np.float32)
        stretch = self._stretch.reshape(self.n, -1) if self.observe_muscles else self._no_stretch
        observe(self.q, self.v, self.n_joints, self.body_length, stretch, obs)
        return obs


class SwimEnv(gym.Env):
    """One swimmer (``salamuscle/Swim-v0``, ``salamuscle/SwimCPG-v0``); the keyword
    arguments are `SwimmerBatch`'s."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, **options: Any) -> None:
        self.batch = SwimmerBatch(1, **options)
        self.action_space = self.batch.action_space()
        self.observation_space = self.batch.observation_space()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.reset(np.array([0]), [self.np_random])
        return self.batch.observations()[0], {}

    def step(self, action):
        obs, rewards, terminated, info = self.batch.step(np.asarray(action)[None])
        return (
            obs[0],
            float(rewards[0]),
            bool(terminated[0]),
            False,
            {k: v[0].item() for k, v in info.items()},
        )


class SwimVectorEnv(VectorEnv):
    """``num_envs`` swimmers stepped in one batched engine call per step, each the same
    bits as a `SwimEnv` stepped alone; copies reset on the step after their episode ends
    (Gymnasium's next-step autoreset). ``max_episode_steps`` truncates an episode; the
    other keyword arguments are `SwimmerBatch`'s."""

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, max_episode_steps: int = 500, **options: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise InputError(f"num_envs must be a whole number >= 1, got {num_envs!r}.")
        self.num_envs = num_envs
        self.batch = SwimmerBatch(num_envs, **options)
        self.single_action_space = self.batch.action_space()
        self.single_observation_space = self.batch.observation_space()
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.max_episode_steps = int(max_episode_steps)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._done = np.zeros(num_envs, dtype=bool)
        self._rngs: list[np.random.Generator] = []

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        # the generator a single env's reset(seed=s) makes
        self._rngs = [gym.utils.seeding.np_random(s)[0] for s in seeds]
        everyone = np.arange(self.num_envs)
        self.batch.reset(everyone, self._rngs)
        self._elapsed[:] = 0
        self._done[:] = False
        return self.batch.observations(), {}

    def step(self, actions):
        actions = np.array(actions, dtype=float)
        restart = np.flatnonzero(self._done)
        # a copy being reset takes no action: hold its muscles off, its CPG at rest drive
        actions[restart] = self.single_action_space.low
        obs, rewards, terminated, info = self.batch.step(actions)
        self._elapsed += 1
        truncated = (self._elapsed >= self.max_episode_steps) & ~terminated
        if restart.size:
            self.batch.reset(restart, [self._rngs[i] for i in restart])
            obs = self.batch.observations()
            rewards[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
            self._elapsed[restart] = 0
        self._done = terminated | truncated
        return obs, rewards, terminated, truncated, info
