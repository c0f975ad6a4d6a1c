"""The compiled, batched simulator (numba). It imports only the muscle, joint, wave, energy
and EMG kernels: robots and parameters reach it packed into flat arrays by
`salamuscle.simulate`."""

from salamuscle.engine.batch import (
    INTEGRATOR_BDF2,
    INTEGRATOR_EULER,
    INTEGRATOR_EXTRAPOLATED,
    rollout,
    specialised_rollout,
)
from salamuscle.engine.dynamics import (
    BLOCK,
    LINK_COLUMNS,
    accelerations,
    energy_momentum,
    generalized_accelerations,
)
from salamuscle.engine.forces import (
    MODE_MUSCLE,
    MODE_PD,
    MODE_PRESCRIBED,
    MODE_TORQUE,
    STIM_BURSTS,
    STIM_CPG,
    STIM_HELD,
    STIM_TABLE,
)

__all__ = [
    "BLOCK",
    "INTEGRATOR_BDF2",
    "INTEGRATOR_EULER",
    "INTEGRATOR_EXTRAPOLATED",
    "LINK_COLUMNS",
    "MODE_MUSCLE",
    "MODE_PD",
    "MODE_PRESCRIBED",
    "MODE_TORQUE",
    "STIM_BURSTS",
    "STIM_CPG",
    "STIM_HELD",
    "STIM_TABLE",
    "accelerations",
    "energy_momentum",
    "generalized_accelerations",
    "rollout",
    "specialised_rollout",
]
