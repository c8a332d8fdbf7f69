"""Config factory of the DragMesh-2 opening task: from the reference grasp, open the part.

Observation groups (the study's): ``actor`` = hand joint positions (51, relative to the grasp) and
velocities (51, x0.1), handle pose (7), palm-to-handle vector and distance (4), part joint value
and velocity (2), task features (3); ``history`` = the last K = 16 frames of PD tracking error
(51) and action (51), (N, 16, 102); ``critic`` = actor + the true damping scale + hand-handle
contact forces; ``pica`` = PICA's four targets over the last 5 steps (never a policy input).
Action: 51 values in [-1, 1]; the PD targets are the joints' *current* positions + 0.05 a rad (or
m), the reference's control (``ActionCfg.mode="relative"``): against a stop the force is
kp x 0.05 x |a| up to the effort limit, a = 0 exerts none, and the grip holds only while the
fingers squeeze.

Reward, per step (``reward_per_second=False``: the weights are the study's per-step values):
palm approach -0.25 d + 0.10 exp(-5 d), opening progress +250 per unit of normalized opening,
action -0.002 mean(a^2) (the reference's mean over the 51 components), contact distance
-0.5 relu(d - 0.08)^2, time -0.05, detachment -50 (terminal), success +100 (terminal).
"""

from __future__ import annotations

from dataclasses import replace

import mujoco

from contactmimic.assets.articulated.library import resolve_object
from contactmimic.assets.articulated.objects import ObjectInfo
from contactmimic.assets.smplx_hand import JOINT_NAMES, PALM_SITE, WRIST_JOINTS, HandCfg
from contactmimic.envs import mdp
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
from contactmimic.envs.mixed import MixedEnvCfg, with_sim
from contactmimic.errors import ConfigError, check
from contactmimic.sim.backend import SimCfg
from contactmimic.tasks.articulated import mdp as task_mdp
from contactmimic.tasks.articulated.demo import grasp_and_demo
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX, TIMESTEP, articulated_spec, hand_contact_spec

DECIMATION = 10
"""Physics at 500 Hz under a 50 Hz policy."""
EPISODE_STEPS = 300
HISTORY_LENGTH = 16
ACTION_STEP = 0.05
"""Largest PD target increment per step (rad or m)."""
DAMPING_TRAIN = (1.0, 2.0)
GRASP_NOISE = 0.002
"""Reset noise: each wrist joint starts U(-0.002, 0.002) m or rad off the reference grasp, so
episodes differ (training and evaluation; the calibration uses 0)."""
SUCCESS_DEFINITIONS = ("demo", "range")


def success_threshold(info: ObjectInfo, definition: str) -> float:
    """Joint value past which an episode succeeds: half the demo's opening, or half the range."""
    if definition not in SUCCESS_DEFINITIONS:
        raise ConfigError(f"success definition must be one of {SUCCESS_DEFINITIONS}, got {definition!r}.")
    if definition == "demo":
        return 0.5 * info.demo_opening
    return info.range[0] + 0.5 * (info.range[1] - info.range[0])


def build_articulated_scene(object_name: str, hand: HandCfg | None = None) -> tuple[Scene, ObjectInfo]:
    """The compiled scene of one object with the reference grasp as keyframe 0 (qpos and ctrl)."""
    key, spec, info = resolve_object(object_name)
    grasp, _ = grasp_and_demo(key, lambda: (spec, info), hand)
    scene = articulated_spec(spec, info, grasp.mount, hand)
    scene.add_key(name="grasp", qpos=grasp.qpos.tolist(), ctrl=grasp.ctrl.tolist())
    model: mujoco.MjModel = scene.compile()
    return Scene(model=model, contact=hand_contact_spec(info), actuators=JOINT_NAMES), info


def articulated_env_cfg(
    *,
    object: str = "drawer_wide",
    seed: int = 0,
    damping_range: tuple[float, float] = DAMPING_TRAIN,
    history_length: int = HISTORY_LENGTH,
    success: str = "demo",
    privileged_critic: bool = True,
    terminate_on_success: bool = True,
    hand: HandCfg | None = None,
    grasp_noise: float = GRASP_NOISE,
) -> EnvCfg:
    """A fresh config of the opening task on ``object`` (a default name or an imported directory)."""
    check(
        len(damping_range) == 2 and 0 < damping_range[0] <= damping_range[1],
        f"damping_range must be (low, high) with 0 < low <= high, got {damping_range}.",
    )
    check(grasp_noise >= 0, f"grasp_noise must be >= 0, got {grasp_noise}.")
    _, info = build_articulated_scene(object, hand)
    success_q = success_threshold(info, success)
    joint = OBJECT_PREFIX + info.joint
    handle = OBJECT_PREFIX + info.handle_site
    sim = SimCfg(decimation=DECIMATION)
    step_dt = DECIMATION * TIMESTEP
    palm = {"palm_site": PALM_SITE, "handle_site": handle}
    actor = {
        "hand_pos": ObsTermCfg(mdp.JointPos, {"joints": JOINT_NAMES}),
        "hand_vel": ObsTermCfg(mdp.JointVel, {"joints": JOINT_NAMES}, scale=0.1),
        "handle_pose": ObsTermCfg(task_mdp.SitePose, {"site": handle}),
        "palm_to_handle": ObsTermCfg(task_mdp.PalmToHandle, palm),
        "part": ObsTermCfg(task_mdp.PartState, {"joint": joint, "opening": info.demo_opening}),
        "task": ObsTermCfg(task_mdp.OpeningFeatures, {"joint": joint, "opening": info.demo_opening}),
    }
    critic = dict(actor)
    if privileged_critic:
        critic |= {
            "damping_scale": ObsTermCfg(task_mdp.JointDampingScale, {"joint": joint}),
            "contact_force": ObsTermCfg(mdp.contact_forces, {"scale": 0.05}),
        }
    history = {
        "tracking_error": ObsTermCfg(task_mdp.TrackingError, {"joints": JOINT_NAMES}),
        "last_action": ObsTermCfg(mdp.last_action),
    }
    pica = {
        "targets": ObsTermCfg(
            task_mdp.PicaTargets, {"joint": joint, "opening": info.demo_opening, "joints": JOINT_NAMES, **palm}
        )
    }
    return EnvCfg(
        scene=lambda: build_articulated_scene(object, hand)[0],
        sim=sim,
        episode_length_s=EPISODE_STEPS * step_dt,
        actions=ActionCfg(scale=ACTION_STEP, clip=1.0, mode="relative"),
        observations={
            "actor": ObsGroupCfg(actor),
            "critic": ObsGroupCfg(critic),
            "history": ObsGroupCfg(history, history_length=history_length),
            "pica": ObsGroupCfg(pica),
        },
        rewards={
            "approach": RewardTermCfg(task_mdp.HandleApproach, palm, weight=1.0),
            "progress": RewardTermCfg(
                task_mdp.OpeningProgress, {"joint": joint, "opening": info.demo_opening}, weight=250.0
            ),
            "action": RewardTermCfg(mdp.action_mean_square, weight=-0.002),
            "handle_distance": RewardTermCfg(task_mdp.HandleDistancePenalty, palm, weight=-0.5),
            "time": RewardTermCfg(mdp.alive, weight=-0.05),
            "detachment": RewardTermCfg(task_mdp.termination_flag, {"name": "detached"}, weight=-50.0),
        }
        | (
            {"success": RewardTermCfg(task_mdp.termination_flag, {"name": "success"}, weight=100.0)}
            if terminate_on_success
            else {}
        ),
        terminations={
            "time_out": TerminationTermCfg(mdp.time_out, time_out=True),
            "detached": TerminationTermCfg(task_mdp.Detached, palm | {"threshold": 0.10}),
        }
        | (
            {"success": TerminationTermCfg(task_mdp.OpeningReached, {"joint": joint, "threshold": success_q})}
            if terminate_on_success
            else {}
        ),
        events={
            "damping": EventTermCfg(
                mdp.RandomizeParam,
                {"param": "joint_damping", "names": (joint,), "low": damping_range[0], "high": damping_range[1]},
            ),
        }
        | (
            {
                "grasp_noise": EventTermCfg(
                    mdp.ResetJointsUniform, {"joints": WRIST_JOINTS, "low": -grasp_noise, "high": grasp_noise}
                )
            }
            if grasp_noise
            else {}
        ),
        seed=seed,
        reward_per_second=False,
    )


def articulated_mixed_cfg(*, seed: int = 0, objects: tuple[str, ...] | None = None, **kwargs) -> MixedEnvCfg:
    """The opening task over several objects (default: all seven), 70 worlds split evenly among them
    (``with_sim(cfg, num_envs=N)`` re-splits)."""
    from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS

    objects = tuple(objects or DEFAULT_OBJECTS)
    parts = tuple((name, articulated_env_cfg(object=name, seed=seed + i, **kwargs)) for i, name in enumerate(objects))
    return with_sim(MixedEnvCfg(parts=parts), num_envs=70)


def with_fixed_damping(cfg: EnvCfg, scale: float) -> EnvCfg:
    """The same task with the part's damping fixed at ``scale`` x nominal (evaluation)."""
    check(scale > 0, f"damping scale must be > 0, got {scale}.")
    event = cfg.events["damping"]
    params = dict(event.params) | {"low": scale, "high": scale}
    return replace(cfg, events=dict(cfg.events) | {"damping": replace(event, params=params)})
