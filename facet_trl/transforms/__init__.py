"""FACET as TorchRL transforms, each reusable on its own.

``TransformedEnv(LeggedEnv(...), Compose(PlanarBaseState(), ImpedanceCommand(), ExternalForces(),
ImpedanceReference(), FacetRewards(), ObservationGroups()))`` is a FACET training env
(``facet_trl.make_facet_env`` builds it from a config). ``VirtualWall`` and ``UserForce`` add
forces for the evaluation suite and the viewer (insert them before ``ExternalForces``).
"""

from facet_trl.transforms.external_forces import ExternalForces, ExternalForcesConfig, ScriptedForce
from facet_trl.transforms.facet_rewards import FacetRewards
from facet_trl.transforms.impedance_command import FixedCommand, ImpedanceCommand, ImpedanceCommandConfig
from facet_trl.transforms.impedance_reference import START_TIME_PRESETS, ImpedanceReference
from facet_trl.transforms.observation_groups import ObservationConfig, ObservationGroups
from facet_trl.transforms.planar_state import PlanarBaseState
from facet_trl.transforms.reward_terms import FACET_WEIGHTS, TERMS, VELOCITY_WEIGHTS
from facet_trl.transforms.user_force import UserForce
from facet_trl.transforms.virtual_wall import VirtualWall

__all__ = [
    "FACET_WEIGHTS",
    "START_TIME_PRESETS",
    "TERMS",
    "VELOCITY_WEIGHTS",
    "ExternalForces",
    "ExternalForcesConfig",
    "FacetRewards",
    "FixedCommand",
    "ImpedanceCommand",
    "ImpedanceCommandConfig",
    "ImpedanceReference",
    "ObservationConfig",
    "ObservationGroups",
    "PlanarBaseState",
    "ScriptedForce",
    "UserForce",
    "VirtualWall",
]
