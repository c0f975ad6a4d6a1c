"""Hydrodynamics of each link: resistive quadratic drag and the added mass of the water.

Per link, in its own axes (x along the body, y to its left), with v the velocity of a point
of the link relative to still water (m/s):

- normal drag, integrated along the link: dF_n = -1/2 rho C_n h v_n |v_n| ds;
- tangential drag at the link's centre: F_t = -1/2 rho C_t A_t v_t |v_t|, A_t = L h
  (a skin-friction form on the wetted side);
- lateral added mass m_a = c_a rho pi h^2/4 per unit length (potential flow about a plate of
  height h moving sideways), and the rotational added inertia m_a L^3/12 about the centre.
  They enter the mass matrix, not an explicit force: a tail plate carries ~40 times its own
  mass of water and an explicit added-mass force is unstable.
- optionally (``reactive`` > 0), the reactive force of Lighthill's (1971) large-amplitude
  elongated-body theory at the tail tip: the water's lateral momentum m w per unit length
  that the body sheds into its wake, F = reactive (1/2 m w^2 t - m u w n), with u and w the
  tip's velocity along the last link (t, forward) and across it (n, to its left) and m the
  lateral added mass per unit length at the trailing edge. Over a stroke the added mass'
  force averages to zero: this term is the only mean thrust of ideal-fluid theory. It is
  the tail-end term of the robotic-swimmer models of Boyer, Porez et al. (2008-2014), which
  keep the added mass along the body and add resistive drag, as here.

All coefficients are per kind of link (head, body, tail) and configurable; docs/engine.md
gives the defaults and their sources.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.morphology import Module, Robot

WATER_DENSITY = 1000.0  # kg/m^3


@dataclass(frozen=True)
class LinkWater:
    """Coefficients of one kind of link: drag C_n, C_t (1) and added-mass factor c_a (1)."""

    normal_drag: float
    tangential_drag: float
    added_mass: float = 1.0
    added_inertia: bool = True

    def __post_init__(self) -> None:
        for f in ("normal_drag", "tangential_drag", "added_mass"):
            validation.at_least(f, getattr(self, f), 0.0)


@dataclass(frozen=True)
class Water:
    """Still water acting on a robot. ``enabled=False`` is vacuum (no drag, no added mass).

    Defaults: C_n = 2.567 for modules (the 2007 ODE salamander plugin's lambda_n = 1/2 rho S C
    for the same 0.095 x 0.056 m segments), C_n = 2.0 for tail plates (a flat plate
    broadside); C_t = 0.075 for modules (lambda_t = 0.2 N s^2/m^2, the middle of the
    plugin's 0.1-0.3) and 0.01 for the thin tail plates (turbulent skin friction on two sides).
    ``reactive`` (in [0, 1]) scales Lighthill's tail-tip reactive force: 0 leaves it out, 1
    is the theory's full value; docs/water-validation.md says why the default is off.
    """

    density: float = WATER_DENSITY
    head: LinkWater = field(default_factory=lambda: LinkWater(2.567, 0.075))
    body: LinkWater = field(default_factory=lambda: LinkWater(2.567, 0.075))
    tail: LinkWater = field(default_factory=lambda: LinkWater(2.0, 0.01))
    enabled: bool = True
    reactive: float = 0.0

    def __post_init__(self) -> None:
        validation.positive("water density", self.density, " kg/m^3")
        object.__setattr__(self, "reactive", float(validation.finite("reactive", self.reactive)))
        if not 0.0 <= self.reactive <= 1.0:
            raise InputError(
                f"reactive (the share of Lighthill's tail-tip reactive force) must lie in "
                f"[0, 1], got {self.reactive:g}."
            )

    def coefficients(self, module: Module) -> LinkWater:
        """The coefficients that apply to ``module`` (limb modules count as body)."""
        if module.kind == "head":
            return self.head
        return self.tail if module.kind == "tail" else self.body

    def with_options(self, **options: float) -> Water:
        """A copy with some coefficients changed, named ``<kind>_<field>`` or ``density``.

        Example: ``water.with_options(body_normal_drag=3.1, tail_added_mass=0.5)``; ``reactive``
        and ``enabled`` are also accepted.
        """
        changes: dict[str, object] = {}
        kinds = {k: getattr(self, k) for k in ("head", "body", "tail")}
        names = [f.name for f in fields(LinkWater)]
        for key, value in options.items():
            if key in ("density", "enabled", "reactive"):
                changes[key] = value
                continue
            kind, _, name = key.partition("_")
            if kind not in kinds or name not in names:
                allowed = "|".join(names)
                raise InputError(
                    f"unknown water option {key!r}; use density, reactive or "
                    f"<head|body|tail>_<{allowed}>."
                )
            kinds[kind] = replace(kinds[kind], **{name: value})
        return replace(self, **kinds, **changes)


VACUUM = Water(enabled=False)


@dataclass(frozen=True)
class LinkHydrodynamics:
    """Per-link arrays for the engine: drag factors 1/2 rho C A (N s^2/m^2), the added mass
    normal to the link (kg; none along it), the added inertia about its centre (kg m^2), and
    the reactive factor ``reactive`` m (kg/m) of the tail-tip force, zero but for the last link.
    """

    normal_drag: np.ndarray
    tangential_drag: np.ndarray
    added_mass_normal: np.ndarray
    added_inertia: np.ndarray
    reactive_mass: np.ndarray


def links(robot: Robot) -> tuple[Module, ...]:
    """Every rigid link of the robot from the head back, tail plates included."""
    return robot.modules + (robot.tail.segments if robot.tail else ())


def link_hydrodynamics(robot: Robot, water: Water) -> LinkHydrodynamics:
    """Drag factors and added masses of every link of ``robot`` in ``water``.

    The reactive term needs a trailing edge: a robot without a tail ends in a blunt module,
    whose wake the theory does not describe, and is refused.
    """
    chain = links(robot)
    n = len(chain)
    names = (
        "normal_drag",
        "tangential_drag",
        "added_mass_normal",
        "added_inertia",
        "reactive_mass",
    )
    out = {name: np.zeros(n) for name in names}
    if water.enabled and water.reactive > 0.0 and robot.tail is None:
        raise InputError(
            f"the reactive water term needs a tail tip, and robot {robot.name!r} has no tail; "
            "use a tailed robot or reactive=0."
        )
    if water.enabled:
        rho = water.density
        for i, link in enumerate(chain):
            c = water.coefficients(link)
            area = link.length * link.height
            out["normal_drag"][i] = 0.5 * rho * c.normal_drag * area
            out["tangential_drag"][i] = 0.5 * rho * c.tangential_drag * area
            added = c.added_mass * rho * math.pi * link.height**2 / 4 * link.length
            out["added_mass_normal"][i] = added
            if c.added_inertia:
                out["added_inertia"][i] = added * link.length**2 / 12
        tip = chain[-1]
        per_length = water.coefficients(tip).added_mass * rho * math.pi * tip.height**2 / 4
        out["reactive_mass"][-1] = water.reactive * per_length
    return LinkHydrodynamics(**out)
