"""Config factory of the press task: hold the fingertip on the pad with the commanded force while
``contact`` is commanded, stay off it otherwise, never touch the base."""

from __future__ import annotations

from contactmimic.envs import mdp
from contactmimic.envs.config import (
    ActionCfg,
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from contactmimic.sim.backend import SimCfg
from contactmimic.tasks.press.mdp import PressPicaTargets
from contactmimic.tasks.press.scene import ACTUATORS, BLOCK_POS, JOINTS, PAD_TOP_Z, build_press_scene

PAD_TOP = (BLOCK_POS[0], 0.0, PAD_TOP_Z)
DECIMATION = 10
"""Physics at 500 Hz (the scene's 2 ms timestep) under a 50 Hz policy, as contact-rich tasks use."""


def press_env_cfg(*, history_length: int = 8, seed: int = 0) -> EnvCfg:
    """A fresh config of the press task."""
    sim = SimCfg(decimation=DECIMATION)
    proprio = {
        "joint_pos": ObsTermCfg(mdp.JointPos, {"joints": JOINTS}),
        "joint_vel": ObsTermCfg(mdp.JointVel, {"joints": JOINTS}, scale=0.1),
        "tip_pos": ObsTermCfg(mdp.BodyPosition, {"bodies": ("tip",), "origin": PAD_TOP}),
        "command": ObsTermCfg(mdp.contact_command),
        "last_action": ObsTermCfg(mdp.last_action),
    }
    critic = dict(proprio) | {"contact_force": ObsTermCfg(mdp.contact_forces, {"scale": 0.1})}
    history = {
        "joint_pos": proprio["joint_pos"],
        "last_action": proprio["last_action"],
        "contact": ObsTermCfg(mdp.contact_labels),
    }
    return EnvCfg(
        scene=build_press_scene,
        sim=sim,
        episode_length_s=4.0,
        actions=ActionCfg(scale=0.5, clip=3.0),
        observations={
            "actor": ObsGroupCfg(proprio),
            "critic": ObsGroupCfg(critic),
            "history": ObsGroupCfg(history, history_length=history_length),
            "pica": ObsGroupCfg({"targets": ObsTermCfg(PressPicaTargets, {"joints": JOINTS})}),
        },
        rewards={
            "command_match": RewardTermCfg(mdp.contact_command_match, weight=1.0),
            "press_force": RewardTermCfg(mdp.contact_force_tracking, {"target_force": 5.0, "sigma": 5.0}, weight=1.0),
            "action_rate": RewardTermCfg(mdp.action_rate_l2, weight=-0.01),
            "joint_limits": RewardTermCfg(mdp.JointPosLimits, {"joints": JOINTS}, weight=-1.0),
            "torque": RewardTermCfg(mdp.ActuatorForceL2, {"actuators": ACTUATORS}, weight=-1e-4),
        },
        terminations={
            "time_out": TerminationTermCfg(mdp.time_out, time_out=True),
            "base_contact": TerminationTermCfg(mdp.IllegalContact, {"body": "tip", "part": "base"}),
        },
        events={
            "command": EventTermCfg(mdp.SampleContactCommand, {"p": 0.5}, mode="reset"),
            "resample_command": EventTermCfg(mdp.SampleContactCommand, {"p": 0.5}, mode="interval", interval_s=2.0),
            "joints": EventTermCfg(mdp.ResetJointsUniform, {"joints": JOINTS, "low": -0.1, "high": 0.1}),
            "damping": EventTermCfg(
                mdp.RandomizeParam, {"param": "joint_damping", "names": JOINTS, "low": 0.5, "high": 2.0}
            ),
        },
        seed=seed,
    )
