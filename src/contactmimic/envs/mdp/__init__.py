"""The shared term library: observation, reward, termination and event terms any task may use.

Terms that only read the env are functions; terms that resolve names to ids once are classes.
Names are resolved at construction and wrong names fail there, listing the valid ones.
"""

from contactmimic.envs.mdp.events import PushRoot, RandomizeParam, ResetJointsUniform, SampleContactCommand
from contactmimic.envs.mdp.observations import (
    BodyPosition,
    JointPos,
    JointVel,
    contact_command,
    contact_distances,
    contact_forces,
    contact_labels,
    last_action,
)
from contactmimic.envs.mdp.rewards import (
    ActuatorForceL2,
    JointPosLimits,
    action_l2,
    action_mean_square,
    action_rate_l2,
    alive,
    contact_command_match,
    contact_force_tracking,
)
from contactmimic.envs.mdp.terminations import IllegalContact, time_out

__all__ = [
    "ActuatorForceL2",
    "BodyPosition",
    "IllegalContact",
    "JointPos",
    "JointPosLimits",
    "JointVel",
    "PushRoot",
    "RandomizeParam",
    "ResetJointsUniform",
    "SampleContactCommand",
    "action_l2",
    "action_mean_square",
    "action_rate_l2",
    "alive",
    "contact_command",
    "contact_command_match",
    "contact_distances",
    "contact_force_tracking",
    "contact_forces",
    "contact_labels",
    "last_action",
    "time_out",
]
