"""The batched env (rsl_rl ``VecEnv`` contract), its configs, managers and term library."""

from contactmimic.envs.config import (
    ActionCfg,
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    Scene,
    TerminationTermCfg,
)
from contactmimic.envs.env import ContactEnv

__all__ = [
    "ActionCfg",
    "ContactEnv",
    "EnvCfg",
    "EventTermCfg",
    "ObsGroupCfg",
    "ObsTermCfg",
    "RewardTermCfg",
    "Scene",
    "TerminationTermCfg",
]
