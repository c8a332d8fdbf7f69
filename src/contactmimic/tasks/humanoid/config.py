"""Config factories of the CONTACTMimic tracking task: one clip (``tracking_env_cfg``; ``sit-chair``
is the built-in sitting clip) or a motion set (``tracking_set_cfg``, worlds split among clips).

BeyondMimic-style tracking (anchor ``torso_link``, 14 tracked bodies) with the contact command of
the clip's labels, aligned with mjlab's tracking task term by term (docs/humanoid.md). Actor:
reference joints (58), anchor position (3, with state estimation) and orientation (6) errors, base
linear (3, with state estimation) and angular velocity (3), projected gravity (3), joint positions
(relative to the knees-bent pose) and velocities (58), last action (29), the contact command with
+-0.1 noise (36), each with mjlab's uniform noise (``ACTOR_NOISE``); critic: the same clean, plus
the base linear velocity, every tracked body's pose in the anchor frame (126) and the true contact
labels (36). Actions: joint targets around the knees-bent pose, 0.25 x effort / stiffness per joint.
Rewards (rates, x control period): anchor position and orientation (0.5, std 0.3 / 0.4), body
positions and orientations relative to the anchor (1.0, std 0.3 / 0.4), body linear and angular
velocities (1.0, std 1.0 / 3.14), action rate (-0.1), joint limits (-10), undesired contacts
(-0.1), contact label matching (4.0) and contact distance (3.0); ``contact=False`` drops the
command and the contact terms (the keypoint-only baseline). Starts by adaptive sampling; domain
randomization and pushes unless ``randomize=False``. See docs/humanoid.md.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import mujoco

from contactmimic.assets.g1.robot import (
    DECIMATION,
    KNEES_BENT,
    ROOT_JOINT,
    TIMESTEP,
    action_scale,
    body_names,
    collision_links,
    home_qpos,
    joint_order,
    knees_bent_ctrl,
)
from contactmimic.assets.props import part_geoms
from contactmimic.contact.spec import add_link_contact_sensors
from contactmimic.envs import mdp
from contactmimic.envs.config import (
    ActionCfg,
    CommandTermCfg,
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    Scene,
    TerminationTermCfg,
)
from contactmimic.envs.mixed import MixedEnvCfg, with_sim
from contactmimic.errors import check
from contactmimic.motion.augment import NO_AUGMENTATION, AugmentCfg
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.motion.scene import clip_props, tracking_scene_spec
from contactmimic.sim.backend import SimCfg
from contactmimic.sim.spec import add_actuator_force_sensors, add_frame_sensors, add_joint_sensors
from contactmimic.tasks.humanoid import mdp as hmdp
from contactmimic.tasks.humanoid.commands import MOTION, MotionCommand
from contactmimic.tasks.humanoid.sampling import AdaptiveCfg
from contactmimic.tasks.humanoid.symmetry import tracking_mirror
from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES


def _clip_of(source) -> MotionClip:
    """A clip from a MotionClip, a zero-argument factory, or a clip file path (loaded once)."""
    if isinstance(source, MotionClip):
        return source
    if callable(source):
        return source()
    return _load_clip(str(source))


@functools.cache
def _load_clip(path: str) -> MotionClip:
    return MotionClip.load(path).validate(joint_names=joint_order())


def build_tracking_scene(clip_source) -> Scene:
    """G1 + the clip's props at their first-frame poses, with every sensor the tracking terms read."""
    clip = _clip_of(clip_source)
    props = clip_props(clip)
    poses = [(clip.object_pos_w[0, o], clip.object_quat_w[0, o]) for o in range(len(props))]
    spec, contact = tracking_scene_spec(props, poses)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    add_link_contact_sensors(spec, [link for link in collision_links() if link not in hmdp.ALLOWED_CONTACT_LINKS])
    add_joint_sensors(spec, joint_order())
    add_actuator_force_sensors(spec, joint_order())  # joint torques, for the evaluation's torque metric
    add_frame_sensors(spec, TRACKED_BODIES, kinds=("pos", "quat", "linvel", "angvel"))
    model = spec.compile()
    qpos = home_qpos(model)  # the knees-bent pose: the default the actions are offsets from (mjlab's)
    for joint, value in KNEES_BENT.items():
        qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    feet = [g for g in range(model.ngeom) if "foot" in model.geom(g).name]
    lowest = min(float(data.geom_xpos[g][2] - model.geom_size[g, 0]) for g in feet)
    qpos[model.jnt_qposadr[model.joint(ROOT_JOINT).id] + 2] -= lowest + 0.001  # standing, soles 1 mm in the floor
    spec.add_key(name="knees_bent", qpos=qpos.tolist(), ctrl=knees_bent_ctrl().tolist())
    return Scene(model=spec.compile(), contact=contact, actuators=tuple(joint_order()))


PUSH_LINEAR = (0.5, 0.5, 0.2)
"""m/s per world axis: BeyondMimic's push ranges (``PushRoot``'s defaults), scaled by ``push_scale``."""
PUSH_ANGULAR = (0.52, 0.52, 0.78)
"""rad/s per body axis, as ``PUSH_LINEAR``."""


def randomization_events(props, push_scale: float = 1.0) -> dict[str, EventTermCfg]:
    """Domain randomization of the tracking task: per world at startup, link masses x U(0.9, 1.1),
    joint friction U(0, 0.3) N m, floor friction x U(0.3, 1.6) (nominal 1: the issue's 0.3-1.6),
    the props' friction x U(0.5, 1.5) and, for free props, their mass x U(0.7, 1.3) (a fixed prop's
    mass has no effect); and pushes of the root every U(1, 3) s (BeyondMimic's velocity ranges times
    ``push_scale``; none at 0)."""
    rand = lambda **p: EventTermCfg(mdp.RandomizeParam, p, mode="startup")  # noqa: E731
    events = {
        "link_masses": rand(param="body_mass", names=tuple(body_names()), low=0.9, high=1.1),
        "joint_friction": rand(
            param="joint_frictionloss", names=tuple(joint_order()), low=0.0, high=0.3, operation="set"
        ),
        "floor_friction": rand(param="geom_friction", names=("floor",), low=0.3, high=1.6),
    }
    if push_scale > 0:
        events["push"] = EventTermCfg(
            mdp.PushRoot,
            {
                "joint": ROOT_JOINT,
                "linear": tuple(push_scale * v for v in PUSH_LINEAR),
                "angular": tuple(push_scale * v for v in PUSH_ANGULAR),
            },
            mode="interval",
            interval_s=(1.0, 3.0),
        )
    geoms = tuple(g for prop in props for part in part_geoms(prop).values() for g in part)
    if geoms:
        events["prop_friction"] = rand(param="geom_friction", names=geoms, low=0.5, high=1.5)
    free = tuple(prop.body_name for prop in props if prop.free)
    if free:
        events["prop_mass"] = rand(param="body_mass", names=free, low=0.7, high=1.3)
    return events


def sit_env_cfg(
    *, seed: int = 0, contact: bool = True, randomize: bool = True, augment: AugmentCfg | bool = True, **kwargs
) -> EnvCfg:
    """The built-in sitting clip onto the chair (task ``sit-chair``); ``kwargs`` as ``tracking_env_cfg``."""
    return tracking_env_cfg(sitting_clip, seed=seed, contact=contact, randomize=randomize, augment=augment, **kwargs)


def paired_clip_path(clip) -> Path | None:
    """The inflated-geometry variant stored next to a clip file (``NAME_inflated.npz``), if any."""
    if isinstance(clip, (str, Path)) and not str(clip).endswith("_inflated.npz"):
        path = Path(clip).with_name(Path(clip).stem + "_inflated.npz")
        return path if path.is_file() else None
    return None


ACTOR_NOISE = {
    "anchor_pos_error": 0.25,
    "anchor_ori_error": 0.05,
    "base_lin_vel": 0.5,
    "base_ang_vel": 0.2,
    "projected_gravity": 0.05,
    "joint_pos": 0.01,
    "joint_vel": 0.5 * 0.05,
}
"""mjlab's uniform observation noise of the tracking policy (the critic reads clean values); the
joint velocities' noise is 0.5 rad/s, times their observation scale 0.05."""


START_NOISE = {"kicked": {}, "still": {"pose_noise": (0.0,) * 6, "velocity_noise": (0.0,) * 6}}
"""The reference-state start's noise by name: the motion command's keyword changes (``kicked``: its
defaults, mjlab's training ranges; ``still``: mjlab's play mode, joint noise only)."""


def tracking_env_cfg(
    clip,
    *,
    seed: int = 0,
    contact: bool = True,
    randomize: bool = True,
    episode_length_s: float | None = None,
    sparse_lambda: float | None = None,
    paired=None,
    augment: AugmentCfg | bool | dict = True,
    state_estimation: bool = True,
    command_noise: float = 0.1,
    observation_noise: bool = True,
    undesired_contacts_weight: float = -0.1,
    action_mode: str = "offset",
    adaptive: AdaptiveCfg | dict | None = None,
    start_noise: str = "kicked",
    pose_std_scale: float = 1.0,
    tight_std: float | None = None,
    feet_std: float | None = None,
    torso_std: float | None = None,
    push_scale: float = 1.0,
    object_std: float | None = None,
    support_termination: tuple[str, ...] = (),
    contact_reward_scale: float = 1.0,
    contact_ramp: tuple[int, int] | None = None,
    action_saturation: bool = False,
    action_clip: float | None = None,
) -> EnvCfg:
    """The tracking task of one clip (a MotionClip, a zero-argument factory of one, or a clip file).

    ``contact=False`` (or a clip without props) is the keypoint-only baseline: no contact command,
    no contact rewards. Episodes end at the clip's last frame; ``episode_length_s`` (default: the
    clip's duration plus 10 steps) bounds them otherwise. ``sparse_lambda`` switches label matching
    to its sparse variant TPR - lambda FPR, for motions with few contacts. ``paired``: the motion's
    inflated-geometry variant (same forms as ``clip``; default: ``NAME_inflated.npz`` beside a clip
    file). ``augment``: the augmentations drawn per world at reset (``motion.augment``); True is
    ``AugmentCfg()``, False the study's no-augmentation ablation (without a contact command there is
    nothing to augment). ``state_estimation=False`` drops what a real G1 cannot observe without a state
    estimator from the actor (the reference anchor's position relative to the robot's; only the
    orientation error stays), so the policy deploys on IMU and encoders alone (``deploy.sim2sim``).
    ``command_noise``: the uniform noise on the observed contact command. ``observation_noise``: the
    actor's uniform noise of mjlab's ranges (``ACTOR_NOISE``); off for evaluation and deployment.
    ``undesired_contacts_weight``: the weight of the undesired-contact count (mjlab's -0.1).
    ``action_mode``: ``offset`` (mjlab's: PD targets around the knees-bent pose) or ``reference``
    (targets around the reference's joint positions at the clock; ``envs.config.ActionCfg``).
    ``adaptive``: the start sampler's settings (``AdaptiveCfg`` or a dict of its fields; None: the
    default, BeyondMimic's). ``start_noise``: ``kicked`` (training's reference-state start: mjlab's
    root pose and velocity noise, up to 0.5 m/s and 0.52 rad/s, plus +-0.1 rad on the joints) or
    ``still`` (mjlab's play mode: the root starts at the reference's pose and velocity, the joint
    noise stays). ``pose_std_scale`` multiplies the four pose terms' stds (anchor and body position
    and orientation; mjlab's 0.3 m / 0.4 rad at 1.0). ``tight_std`` (m) adds a second anchor-position
    and body-position term of that std beside mjlab's loose ones (weights 0.5 and 1.0): the loose
    terms still pull from far, the tight ones keep pulling once the error is under the loose std,
    where exp(-e^2 / 0.3^2) is flat (a 0.2 m error on three of 14 bodies costs 0.09 of it).
    ``object_std`` (m) adds a term on each free prop's world position against the clip's, counted
    while the command asks for contact with it (``FreePropPositionReward``, weight 1.0).
    ``feet_std`` (m) adds a term on the feet's world positions (``FeetPositionReward``, weight 1.0);
    ``torso_std`` (m) one on the torso link's (``WorldPositionReward``, weight 1.0): the chest's lean on
    a prop priced continuously, where ending the episode on its contact removed the support at once.
    ``push_scale`` multiplies the pushes' velocity ranges (0: no pushes, the rest of the randomization
    kept). ``support_termination``: robot links (e.g. ``("torso_link",)``) whose contact, where the
    command does not ask for it, ends the episode (``UndesiredContactTermination``).
    ``contact_reward_scale`` multiplies the two contact rewards' weights (label matching 4.0, distance
    3.0: together above the four pose terms' 3.0). ``contact_ramp`` ``(start, end)``, in control steps
    (24 per PPO iteration in the recipe: ``[36000, 48000]`` is iterations 1500-2000), brings the two
    contact rewards in by a curriculum (``RewardTermCfg.ramp``): none before ``start``, their full
    weights from ``end``, so the policy learns to track before it is paid for contact; the command,
    its observation and the augmentations are there from the start. ``action_saturation``: the action-rate term and the
    last-action observation see the actions the joints' control ranges let through
    (``ActionCfg.saturate``), so an action far past a joint's range costs no more than one at it.
    ``action_clip``: the raw action clamped to [-clip, clip] before anything sees it (the targets, the
    action-rate term, the last-action observation; ``ActionCfg.clip``, rsl_rl wrappers' ``clip_actions``):
    it bounds the action-rate penalty and the last-action input that a runaway action drives, while
    the joints' control ranges end 0.6-8.5 actions from the default pose on all but the four wrist
    pitch and yaw joints (21.7), so a clip of 10 narrows only those."""
    check(action_mode in ("offset", "reference"), f"action_mode must be 'offset' or 'reference', got {action_mode!r}.")
    check(start_noise in START_NOISE, f"start_noise must be one of {sorted(START_NOISE)}, got {start_noise!r}.")
    check(pose_std_scale > 0, f"pose_std_scale must be positive, got {pose_std_scale}.")
    check(tight_std is None or tight_std > 0, f"tight_std must be positive or None, got {tight_std}.")
    check(feet_std is None or feet_std > 0, f"feet_std must be positive or None, got {feet_std}.")
    check(object_std is None or object_std > 0, f"object_std must be positive or None, got {object_std}.")
    check(torso_std is None or torso_std > 0, f"torso_std must be positive or None, got {torso_std}.")
    check(push_scale >= 0, f"push_scale must be 0 (no pushes) or positive, got {push_scale}.")
    check(action_clip is None or action_clip > 0, f"action_clip must be positive or None, got {action_clip}.")
    check(contact_reward_scale > 0, f"contact_reward_scale must be positive, got {contact_reward_scale}.")
    contact_ramp = tuple(contact_ramp) if contact_ramp is not None else None
    links = [link for link in collision_links() if link not in hmdp.ALLOWED_CONTACT_LINKS]
    bad = [link for link in support_termination if link not in links]
    check(not bad, f"support_termination: no link contact sensor for {bad}; valid links: {links}.")
    if isinstance(adaptive, dict):
        adaptive = AdaptiveCfg(**adaptive)
    if isinstance(augment, dict):  # a task override (``--set augment='{"mask": 0.3}'``)
        fields = [f.name for f in dataclasses.fields(AugmentCfg)]
        bad = [k for k in augment if k not in fields]
        check(not bad, f"augment: unknown fields {bad}; valid: {fields}.")
        augment = AugmentCfg(**augment)
    augment = AugmentCfg() if augment is True else (NO_AUGMENTATION if augment is False else augment)
    paired = paired if paired is not None else paired_clip_path(clip)
    sim = SimCfg(decimation=DECIMATION, timestep=TIMESTEP)
    step_dt = DECIMATION * TIMESTEP
    loaded = _clip_of(clip)
    contact = contact and bool(loaded.object_names) and bool(loaded.contact_body_names)
    if not contact and augment.condition is None:  # nothing to augment without a command (an evaluation
        augment, paired = NO_AUGMENTATION, None  # condition still picks the keypoints and the logged command)
    joints = tuple(joint_order())
    estimated = {
        "anchor_pos_error": ObsTermCfg(hmdp.anchor_position_error),
        "base_lin_vel": ObsTermCfg(hmdp.root_lin_vel_b),
    }
    actor = {
        "reference": ObsTermCfg(hmdp.reference_joints),
        **({"anchor_pos_error": estimated["anchor_pos_error"]} if state_estimation else {}),
        "anchor_ori_error": ObsTermCfg(hmdp.anchor_orientation_error),
        **({"base_lin_vel": estimated["base_lin_vel"]} if state_estimation else {}),
        "base_ang_vel": ObsTermCfg(hmdp.base_ang_vel_b),
        "projected_gravity": ObsTermCfg(hmdp.projected_gravity_b),
        "joint_pos": ObsTermCfg(mdp.JointPos, {"joints": joints}),
        "joint_vel": ObsTermCfg(mdp.JointVel, {"joints": joints}, scale=0.05),
        "last_action": ObsTermCfg(mdp.last_action),
    }
    if contact:
        actor["contact_command"] = ObsTermCfg(hmdp.NoisyContactCommand, {"noise": command_noise})
    critic = dict(actor) | estimated | {"body_pose": ObsTermCfg(hmdp.body_pose_b)}
    if loaded.object_names:
        critic["contact_labels"] = ObsTermCfg(mdp.contact_labels)
    if any(prop.free for prop in clip_props(loaded)):
        critic["free_prop_pose"] = ObsTermCfg(hmdp.FreePropPose)  # where the box is, for the critic
    noise = {name: width for name, width in ACTOR_NOISE.items() if name in actor and observation_noise}
    track = lambda kind, std, w: RewardTermCfg(hmdp.TrackingReward, {"kind": kind, "std": std}, weight=w)  # noqa: E731
    k = pose_std_scale
    rewards = {
        "anchor_pos": track("anchor_pos", 0.3 * k, 0.5),
        "anchor_ori": track("anchor_ori", 0.4 * k, 0.5),
        "body_pos": track("body_pos", 0.3 * k, 1.0),
        "body_ori": track("body_ori", 0.4 * k, 1.0),
        "body_lin_vel": track("body_lin_vel", 1.0, 1.0),
        "body_ang_vel": track("body_ang_vel", 3.14, 1.0),
        "action_rate": RewardTermCfg(mdp.action_rate_l2, weight=-0.1),
        "joint_limits": RewardTermCfg(mdp.JointPosLimits, {"joints": joints}, weight=-10.0),
        "undesired_contacts": RewardTermCfg(hmdp.UndesiredContacts, weight=undesired_contacts_weight),
    }
    if object_std is not None and contact:
        check(
            any(getattr(p, "free", False) for p in clip_props(loaded)),
            f"object_std: the clip has no free prop to track (its props: {list(loaded.object_names)}).",
        )
        rewards["object_pos"] = RewardTermCfg(hmdp.FreePropPositionReward, {"std": object_std}, weight=1.0)
    if feet_std is not None:
        rewards["feet_pos"] = RewardTermCfg(hmdp.FeetPositionReward, {"std": feet_std}, weight=1.0)
    if torso_std is not None:
        rewards["torso_pos"] = RewardTermCfg(
            hmdp.WorldPositionReward, {"std": torso_std, "bodies": ("torso_link",)}, weight=1.0
        )
    if tight_std is not None:
        rewards |= {
            "anchor_pos_tight": track("anchor_pos", tight_std, 0.5),
            "body_pos_tight": track("body_pos", tight_std, 1.0),
        }
    if contact:
        rewards |= {
            "contact_match": RewardTermCfg(
                hmdp.contact_label_matching,
                {"sparse_lambda": sparse_lambda},
                weight=4.0 * contact_reward_scale,
                ramp=contact_ramp,
            ),
            "contact_distance": RewardTermCfg(
                hmdp.ContactDistanceReward, weight=3.0 * contact_reward_scale, ramp=contact_ramp
            ),
        }
    return EnvCfg(
        mirror=tracking_mirror(joints, TRACKED_BODIES),
        scene=functools.partial(build_tracking_scene, clip),
        sim=sim,
        episode_length_s=episode_length_s or loaded.duration + 10 * step_dt,
        actions=ActionCfg(
            scale=action_scale(list(joints)), clip=action_clip, mode=action_mode, saturate=action_saturation
        ),
        observations={"actor": ObsGroupCfg(actor, noise=noise), "critic": ObsGroupCfg(critic)},
        rewards=rewards,
        terminations={
            "motion_end": TerminationTermCfg(hmdp.motion_ended, time_out=True),
            "anchor": TerminationTermCfg(hmdp.AnchorTermination, {"height": 0.25, "gravity": 0.8}),
            "end_effector": TerminationTermCfg(hmdp.EndEffectorTermination, {"height": 0.25}),
            **(
                {"support": TerminationTermCfg(hmdp.UndesiredContactTermination, {"links": tuple(support_termination)})}
                if support_termination
                else {}
            ),
        },
        commands={
            MOTION: CommandTermCfg(
                MotionCommand,
                {
                    "clip": functools.partial(_clip_of, clip),
                    "augment": augment,
                    "paired": None if paired is None else functools.partial(_clip_of, paired),
                    **START_NOISE[start_noise],
                    **({} if adaptive is None else {"adaptive": adaptive}),
                },
            )
        },
        events=randomization_events(clip_props(loaded), push_scale) if randomize else {},
        seed=seed,
    )


def tracking_set_cfg(clips, *, seed: int = 0, contact: bool = True, randomize: bool = True) -> MixedEnvCfg:
    """One task over a motion set: the worlds split evenly among the clip files ``clips`` (their
    props must give the same contact parts, so the command has one shape); episodes are bounded by
    the longest clip, each ends at its own clip's last frame."""
    clips = [str(c) for c in clips]
    check(len(clips) >= 1, "a motion set needs at least one clip.")
    longest = max(_clip_of(c).duration for c in clips) + 10 * DECIMATION * TIMESTEP
    names = [Path(c).stem for c in clips]
    check(len(set(names)) == len(names), f"clip names in a motion set must be unique, got {names}.")
    parts = tuple(
        (name, tracking_env_cfg(c, seed=seed + i, contact=contact, randomize=randomize, episode_length_s=longest))
        for i, (name, c) in enumerate(zip(names, clips, strict=True))
    )
    return with_sim(MixedEnvCfg(parts=parts), num_envs=64)
