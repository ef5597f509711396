"""The thesis's validation cases (Choi 2012, Tables 2-1, 2-2 and 3-1).

Uniform rods throughout (centre of mass at L/2, I_c = m L²/12).  Initial
positions (``--case``): vertical θ1(0) = −π/2, intermediate −π/4,
horizontal 0; θ2(0) = 0; everything at rest with r = ṙ = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # listing the cases (``equipoise cases``) imports neither NumPy nor CasADi
    import numpy as np

    from equipoise.system.assembly import System

INITIAL_ANGLES = {"vertical": -math.pi / 2, "intermediate": -math.pi / 4, "horizontal": 0.0}

# Table 3-1 secondary system (also Table 2-2): m, k, c, r0
SMD_PARAMETERS = {"mass": 0.2, "k": 1000.0, "c": 30.0, "r0": 0.0}

# the thesis's own start: chapter 2 releases the link from horizontal, chapter 3 from -pi/4
DEFAULT_VARIANTS = {"one-link": "horizontal", "one-link-smd": "horizontal", "two-link-smd": "intermediate",
                    "human-stand": "backpack"}
HUMAN_STAND_VARIANTS = ("backpack", "no-backpack")
HUMAN_STAND = ("a sagittal 75 kg, 1.78 m human, feet fixed, holding an upright posture by joint PD control, "
               "a 15 kg backpack on springs at 'back' swaying after a push")


@dataclass(frozen=True, eq=False)
class Case:
    name: str
    description: str
    system: System
    x0: np.ndarray
    default_variant: str
    t_end: float = 3.0
    tau: object = None  # the input the case runs with (anything simulate's tau= takes), None: no actuation
    # (traj, system) -> (summary key, numbers, one console line): what a run of this case leads with, or None
    key_numbers: object = None


def _build(name: str, variant: str) -> Case:
    from equipoise.equipment.types import SpringMassDamper
    from equipoise.model.builders import planar_chain
    from equipoise.system.assembly import assemble

    if name == "human-stand":
        from equipoise.cases.human_stand import human_stand

        if variant not in HUMAN_STAND_VARIANTS:
            raise KeyError(f"unknown variant '{variant}' of human-stand; choose one of {', '.join(HUMAN_STAND_VARIANTS)}")
        from equipoise.cases.human_stand import stance_key_numbers

        sysm, x0, ctrl = human_stand(backpack=variant == "backpack")
        return Case(name, HUMAN_STAND, sysm, x0, DEFAULT_VARIANTS[name], tau=ctrl, key_numbers=stance_key_numbers)
    if variant not in INITIAL_ANGLES:
        raise KeyError(f"unknown initial position '{variant}'; choose one of {', '.join(INITIAL_ANGLES)}")
    th1 = INITIAL_ANGLES[variant]
    if name == "one-link":
        sysm = assemble(planar_chain([1.0], [1.0], name="one-link"))
        return Case(name, "one uniform rod pendulum (Table 2-1)", sysm, sysm.initial_state([th1]),
                    DEFAULT_VARIANTS[name])
    if name == "one-link-smd":
        prim = planar_chain([1.0], [1.0], name="one-link")
        sysm = assemble(prim, [SpringMassDamper("smd", "tip1", **SMD_PARAMETERS)])
        return Case(name, "one rod with a spring-mass-damper at its tip (Table 2-2)", sysm,
                    sysm.initial_state([th1]), DEFAULT_VARIANTS[name])
    if name == "two-link-smd":
        prim = planar_chain([1.2, 0.9], [1.2, 0.8], name="two-link")
        sysm = assemble(prim, [SpringMassDamper("smd", "tip2", **SMD_PARAMETERS)])
        return Case(name, "two rods with a spring-mass-damper at the tip of link 2 (Table 3-1)", sysm,
                    sysm.initial_state([th1, 0.0]), DEFAULT_VARIANTS[name])
    raise KeyError(f"unknown case '{name}'; built-in cases are {', '.join(CASES)}")


CASES = {
    "one-link": "one uniform rod pendulum (Table 2-1)",
    "one-link-smd": "one rod with a spring-mass-damper at its tip (Table 2-2)",
    "two-link-smd": "two rods with a spring-mass-damper at the tip of link 2 (Table 3-1)",
    "human-stand": HUMAN_STAND,
}


# the --case values of each case
VARIANTS = {name: (HUMAN_STAND_VARIANTS if name == "human-stand" else tuple(INITIAL_ANGLES)) for name in CASES}


def get_case(name: str, variant: str | None = None) -> Case:
    """Built-in case ``name`` from initial position ``variant`` (default: the thesis's own)."""
    if name not in CASES:
        raise KeyError(f"unknown case '{name}'; built-in cases are {', '.join(CASES)}")
    return _build(name, variant or DEFAULT_VARIANTS[name])
