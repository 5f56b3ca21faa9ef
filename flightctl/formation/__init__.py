"""The seed chapter's second case study (secs. 8.4-8.5): a follower satellite flown around its leader
on Hill's equations by the SMC/SMDO of the SMC library, with pulse-width-modulated on-off thrusters,
against a conventional dead-band SMC (pure computation; docs/formation.md)."""

from flightctl.formation.control import ConventionalSMC, SmdoFormationControl, natural_frequency_damping
from flightctl.formation.hill import KM_PER_TAU2_IN_MPS2, KM_PER_TAU_IN_MPS, MEAN_MOTION_RPS, TAU_S, HillPlant
from flightctl.formation.loop import CONTROLLERS, FormationConfig, FormationConfigError, FormationRun, simulate
from flightctl.formation.reference import FOLLOWER_START, REFERENCE, Ellipse
from flightctl.formation.thrusters import PwmThrusters

__all__ = [
    "CONTROLLERS",
    "ConventionalSMC",
    "Ellipse",
    "FOLLOWER_START",
    "FormationConfig",
    "FormationConfigError",
    "FormationRun",
    "HillPlant",
    "KM_PER_TAU2_IN_MPS2",
    "KM_PER_TAU_IN_MPS",
    "MEAN_MOTION_RPS",
    "PwmThrusters",
    "REFERENCE",
    "SmdoFormationControl",
    "TAU_S",
    "natural_frequency_damping",
    "simulate",
]
