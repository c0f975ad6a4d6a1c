"""Gymnasium environments of the robot swimming (`salamuscle.envs.swimmer`), registered as
``salamuscle/Swim-v0`` (per-muscle stimulation) and ``salamuscle/SwimCPG-v0`` (the CPG's
drive and turning); `SwimVectorEnv` steps many copies in one engine call."""

import gymnasium as gym

from salamuscle.envs.swimmer import SwimEnv, SwimmerBatch, SwimVectorEnv

MAX_EPISODE_STEPS = 500  # 10 s at the default 20 ms control period

for _id, _control in (("salamuscle/Swim-v0", "muscles"), ("salamuscle/SwimCPG-v0", "cpg")):
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point="salamuscle.envs.swimmer:SwimEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"control": _control},
            vector_entry_point="salamuscle.envs.swimmer:SwimVectorEnv",
        )

__all__ = ["MAX_EPISODE_STEPS", "SwimEnv", "SwimVectorEnv", "SwimmerBatch"]
