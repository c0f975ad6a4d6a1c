"""The engine's chain built in MuJoCo, an independent reference for its dynamics."""

import numpy as np

from salamuscle.engine import dynamics


def chain_xml(
    links: np.ndarray,
    stiffness: np.ndarray | None = None,
    timestep: float = 1e-4,
    integrator: str = "RK4",
) -> str:
    """MJCF of a planar chain in vacuum: a free planar head (slide x, slide y, hinge z) and
    hinges whose angle is theta (axis -z, since theta = phi_parent - phi_child)."""
    stiffness = np.zeros(links.shape[0] - 1) if stiffness is None else stiffness
    body = ""
    for i in range(links.shape[0] - 1, -1, -1):
        inertia = links[i, dynamics.LINK_INERTIA]
        inertial = (
            f'<inertial pos="{-links[i, dynamics.LINK_COM]} 0 0" '
            f'mass="{links[i, dynamics.LINK_MASS_X]}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>'
        )
        if i == 0:
            joints = (
                '<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
                '<joint type="hinge" axis="0 0 1"/>'
            )
            pos = "0 0 0"
        else:
            joints = f'<joint type="hinge" axis="0 0 -1" stiffness="{stiffness[i - 1]}"/>'
            pos = f"{-links[i - 1, dynamics.LINK_LENGTH]} 0 0"
        body = f'<body pos="{pos}">{joints}{inertial}{body}</body>'
    return (
        f'<mujoco><option timestep="{timestep}" gravity="0 0 0" integrator="{integrator}">'
        f'<flag contact="disable"/></option><worldbody>{body}</worldbody></mujoco>'
    )
