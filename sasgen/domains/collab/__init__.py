"""Shared workspace collaboration domain (`docs/domains.md` §4, paper App. D.2, E, F.1).

.. autosummary::

    CollabDomain
    HumanMDP
    CollabHuman
    CollabPolicy
    CollabRobot
    SelfCollisionMonitor
    run_episode
"""

from sasgen.domains.collab.collision import SelfCollisionMonitor
from sasgen.domains.collab.domain import OCCUPANCY_HI, OCCUPANCY_LO, CollabDomain
from sasgen.domains.collab.episode import EpisodeResult, run_episode
from sasgen.domains.collab.human import HUMAN_START, CollabHuman, HumanState, Status
from sasgen.domains.collab.mdp import HumanMDP, MDPParams
from sasgen.domains.collab.robot import CollabPolicy, CollabRobot, RobotState

__all__ = [
    "CollabDomain",
    "CollabHuman",
    "CollabPolicy",
    "CollabRobot",
    "EpisodeResult",
    "HUMAN_START",
    "HumanMDP",
    "HumanState",
    "MDPParams",
    "OCCUPANCY_HI",
    "OCCUPANCY_LO",
    "RobotState",
    "SelfCollisionMonitor",
    "Status",
    "run_episode",
]
