"""Terms of the CONTACTMimic tracking task: a motion reference per world, BeyondMimic-style tracking
rewards and terminations, and the contact terms.

``MotionReference`` (a startup event) puts the clip on the env as ``env.motion``; ``AdvanceMotion``
(an every-step interval event) moves each world's clock and publishes the clip's contact labels
as ``env.commands["contact"]``; ``ResetToReference`` (a reset event) starts episodes at sampled
frames from the reference state plus noise (reference-state initialization). Robot quantities
come from sensors: frame position, orientation and velocities of the anchor and tracked bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import torch

from contactmimic import quat
from contactmimic.assets.g1.robot import ROOT_JOINT
from contactmimic.assets.props import free_joint_name, prop_of_free_joint
from contactmimic.contact.rewards import contact_distance, label_matching
from contactmimic.contact.spec import link_contact_sensor_name
from contactmimic.errors import ConfigError
from contactmimic.motion.augment import NO_AUGMENTATION, REMOVED_OFFSET, AugmentCfg, AugmentStats
from contactmimic.motion.augment import command as augment_command
from contactmimic.motion.augment import draw as draw_augmentation
from contactmimic.motion.clip import MotionClip
from contactmimic.sim.backend import WorldParam
from contactmimic.tasks.humanoid.sampling import DEFAULT_ADAPTIVE, AdaptiveCfg, AdaptiveSampler
from contactmimic.tasks.humanoid.tracking import (
    END_EFFECTORS,
    ERROR_KINDS,
    TRACKED_BODIES,
    BodyFrames,
    tracking_state,
)

ANCHOR = "torso_link"


class MotionState:
    """The clip (and its paired clip, if any) as tensors, each world's frame index, and each world's
    augmentation (``motion.augment``).

    With a paired clip (the motion's inflated-geometry variant, same length), both clips' frames are
    stacked along time, the original's first: ``time`` indexes the stack, so every term reading
    ``body_pos[time]`` follows whichever clip its world tracks; ``offset`` is the first frame of the
    world's clip, ``label_offset`` that of the clip whose labels it is commanded."""

    def __init__(self, env: Any, clip: MotionClip, paired: MotionClip | None = None,
                 augment: AugmentCfg = NO_AUGMENTATION) -> None:
        if paired is not None:
            _check_pair(clip, paired)
            clip = _stacked(clip, paired)
        self.num_segments = 1 if paired is None else 2
        robot_joints = [mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_JOINT, int(env.model.actuator_trnid[i, 0]))
                        for i in env.actuator_ids.tolist()]
        cols = clip.joint_index(robot_joints)
        missing = [b for b in TRACKED_BODIES if b not in clip.body_names]
        if missing:
            raise ConfigError(f"the clip lacks tracked bodies {missing}.")
        rows = [clip.body_names.index(b) for b in TRACKED_BODIES]
        dev = env.device
        f = lambda x: torch.as_tensor(x, dtype=torch.float32, device=dev)  # noqa: E731
        self.num_frames, self.fps = clip.num_frames // self.num_segments, clip.fps
        """Frames of one clip (the stack holds ``num_segments`` clips of this length)."""
        self.root_pos, self.root_quat = f(clip.root_pos), f(clip.root_quat)
        self.joint_pos, self.joint_vel = f(clip.joint_pos[:, cols]), f(clip.joint_vel[:, cols])
        self.body_pos, self.body_quat = f(clip.body_pos_w[:, rows]), f(clip.body_quat_w[:, rows])
        self.body_lin_vel, self.body_ang_vel = f(clip.body_lin_vel_w[:, rows]), f(clip.body_ang_vel_w[:, rows])
        self.root_lin_vel, self.root_ang_vel = f(clip.body_lin_vel_w[:, 0]), f(clip.body_ang_vel_w[:, 0])
        self.anchor = TRACKED_BODIES.index(ANCHOR)
        self.anchor_rot = quat.to_matrix(self.body_quat[:, self.anchor])  # (F, 3, 3)
        self.end_effectors = torch.tensor([TRACKED_BODIES.index(b) for b in END_EFFECTORS], device=dev)
        self.labels = torch.as_tensor(clip.contact_labels, dtype=torch.bool, device=dev)
        self.object_names = clip.object_names
        self.object_pos, self.object_quat = f(clip.object_pos_w), f(clip.object_quat_w)
        c, p = len(clip.contact_body_names), len(clip.part_names)
        if clip.contact_points_w.size:
            missing = [link for link in clip.contact_frame_links if link not in TRACKED_BODIES]
            if missing:
                raise ConfigError(f"the clip's contact frame links {missing} are not tracked bodies {TRACKED_BODIES}.")
            self.contact_links = torch.tensor([TRACKED_BODIES.index(link) for link in clip.contact_frame_links],
                                              device=dev)
            self.contact_points_w, self.contact_points_b = f(clip.contact_points_w), f(clip.contact_points_b)
        else:  # no contact points: the contact-distance reward is unavailable (``contact_distance_reward`` says so)
            self.contact_links = torch.zeros(0, dtype=torch.long, device=dev)
            self.contact_points_w = self.contact_points_b = torch.zeros(self.num_frames, 0, p, 3, device=dev)
        self.has_contact_points = bool(clip.contact_points_w.size) and c > 0
        self.time = torch.zeros(env.num_envs, dtype=torch.long, device=dev)
        """(N,) each world's current frame in the stack."""
        n, shape = env.num_envs, tuple(self.labels.shape[1:])
        self.offset = torch.zeros(n, dtype=torch.long, device=dev)
        self.label_offset = torch.zeros(n, dtype=torch.long, device=dev)
        self.flip = torch.zeros((n, *shape), dtype=torch.bool, device=dev)
        self.off = torch.zeros((n, *shape), dtype=torch.bool, device=dev)
        self.stand_still = torch.zeros(n, dtype=torch.bool, device=dev)
        self.removed = torch.zeros(n, dtype=torch.bool, device=dev)
        self.augment = augment
        self.augment_stats = AugmentStats()
        self.active_pairs = self.labels[:self.num_frames].any(dim=0)
        """(B, P) pairs the original clip ever puts in contact (flips choose among them)."""

    @property
    def local_time(self) -> torch.Tensor:
        """(N,) each world's frame within its own clip."""
        return self.time - self.offset


def _check_pair(clip: MotionClip, paired: MotionClip) -> None:
    for name in ("num_frames", "fps", "joint_names", "body_names", "contact_body_names", "part_names", "object_names"):
        if getattr(clip, name) != getattr(paired, name):
            raise ConfigError(f"the paired clip must match the clip in {name}: {getattr(paired, name)!r} vs "
                              f"{getattr(clip, name)!r}.")


def _stacked(clip: MotionClip, paired: MotionClip) -> MotionClip:
    """One clip holding both clips' frames, the original's first (velocities stay per clip)."""
    import numpy as np

    arrays = {}
    for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w", "body_lin_vel_w",
                 "body_ang_vel_w", "object_pos_w", "object_quat_w", "contact_labels", "contact_points_w",
                 "contact_points_b"):
        a, b = getattr(clip, name), getattr(paired, name)
        if a.size == 0 and b.size == 0:
            continue
        if (a.size == 0) != (b.size == 0):
            raise ConfigError(f"the paired clip must have {name} exactly when the clip has.")
        arrays[name] = np.concatenate([a, b], axis=0)
    return clip.with_(**arrays)


class MotionReference:
    """Startup event: ``env.motion`` from ``clip`` (a MotionClip or a zero-argument factory), with
    its optional ``paired`` clip (same forms) and the augmentation config."""

    def __init__(self, env: Any, clip, paired=None, augment: AugmentCfg = NO_AUGMENTATION) -> None:
        clip = clip() if callable(clip) else clip
        paired = paired() if callable(paired) else paired
        env.motion = MotionState(env, clip, paired, augment)
        if augment.enabled and hasattr(env, "log_providers"):  # how often each augmentation was drawn, for the logs
            stats = env.motion.augment_stats
            env.log_providers.append(lambda: {f"Augment/{k}": v for k, v in stats.fractions().items()})
        if env.contact_sensor is not None:
            shape = (env.num_envs, env.contact_sensor.num_bodies, env.contact_sensor.num_parts)
            if tuple(env.motion.labels.shape[1:]) != shape[1:]:
                raise ConfigError(f"clip labels {tuple(env.motion.labels.shape[1:])} do not match the scene's "
                                  f"contact bodies x parts {shape[1:]}.")
            env.commands["contact"] = torch.zeros(shape, dtype=torch.bool, device=env.device)

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        pass


def _publish(env: Any) -> None:
    if "contact" in env.commands:
        m = env.motion
        env.commands["contact"][:] = augment_command(m.labels, m.label_offset + m.local_time, m.flip, m.off)


def advance_motion(env: Any, env_ids: torch.Tensor) -> None:
    """Every step: the worlds' clocks move one frame (they stop at their clip's last frame; worlds
    standing still stay at frame 0)."""
    m = env.motion
    step = (~m.stand_still[env_ids]).long()
    local = (m.local_time[env_ids] + step).clamp(max=m.num_frames - 1)
    m.time[env_ids] = m.offset[env_ids] + local
    _publish(env)


class ResetToReference:
    """Reset event: start each world at a frame of the clip (all but the last ``margin_frames``),
    in the reference state plus uniform noise on the root and joints. Frames are drawn by
    ``AdaptiveSampler`` (per-bin failure rate, BeyondMimic) unless ``adaptive`` is None (uniform).
    Worlds that end by a termination (not a time-out) count as failures at their current frame."""

    def __init__(self, env: Any, pos_noise: float = 0.02, joint_noise: float = 0.05, margin_frames: int = 10,
                 adaptive: AdaptiveCfg | None = DEFAULT_ADAPTIVE) -> None:
        model = env.model
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        root = model.joint(ROOT_JOINT).id
        self._root_q, self._root_v = int(model.jnt_qposadr[root]), int(model.jnt_dofadr[root])
        # free props (``<object>/free``) start at the clip's object pose of the start frame
        names = env.motion.object_names
        self._props = [(names.index(prop_of_free_joint(model.joint(j).name)), int(model.jnt_qposadr[j]))
                       for j in free if j != root and prop_of_free_joint(model.joint(j).name) in names]
        joints = [int(model.actuator_trnid[i, 0]) for i in env.actuator_ids.tolist()]
        self._joint_q = torch.tensor([int(model.jnt_qposadr[j]) for j in joints])
        self._joint_v = torch.tensor([int(model.jnt_dofadr[j]) for j in joints])
        self._pos_noise, self._joint_noise, self._margin = pos_noise, joint_noise, margin_frames
        # fixed props (no free joint): object removal moves their bodies, per world
        fixed = [model.body(name).id for name in names
                 if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, free_joint_name(name)) < 0
                 and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0]
        self._fixed_props = torch.tensor(fixed, dtype=torch.long)
        self._fixed_pos = torch.as_tensor(model.body_pos[fixed], dtype=torch.float64, device=env.device).reshape(
            len(fixed), 3)
        m = env.motion
        self.sampler = None if adaptive is None else AdaptiveSampler(
            m.num_frames, m.fps, max(m.num_frames - margin_frames, 1), adaptive)

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        m = env.motion
        n = env_ids.numel()
        high = max(m.num_frames - self._margin, 1)
        if self.sampler is None:
            local = torch.randint(0, high, (n,), generator=env.generator, device=env.device)
        else:
            failed = env.termination_manager.terminated[env_ids]
            self.sampler.record(m.local_time[env_ids][failed])
            local = self.sampler.sample(n, env.generator)
        self._augment(env, env_ids)
        local = torch.where(m.stand_still[env_ids], 0, local)
        if m.augment.condition is not None:  # an evaluation condition: every episode from the first frame
            local = torch.zeros_like(local)
        start = m.offset[env_ids] + local
        m.time[env_ids] = start
        def noise(scale: float, *shape: int) -> torch.Tensor:
            return (torch.rand(shape, generator=env.generator, dtype=torch.float64, device=env.device) * 2 - 1) * scale

        q, v = env.reset_qpos, env.reset_qvel
        q[:, self._root_q:self._root_q + 3] = m.root_pos[start].double() + noise(self._pos_noise, n, 3)
        q[:, self._root_q + 3:self._root_q + 7] = m.root_quat[start].double()
        q[:, self._joint_q] = m.joint_pos[start].double() + noise(self._joint_noise, n, len(self._joint_q))
        v[:, self._root_v:self._root_v + 3] = m.root_lin_vel[start].double()
        # a free joint's angular velocity is in the body frame
        v[:, self._root_v + 3:self._root_v + 6] = quat.rotate_inverse(m.root_quat[start],
                                                                       m.root_ang_vel[start]).double()
        v[:, self._joint_v] = m.joint_vel[start].double()
        away = m.removed[env_ids].double()[:, None] * torch.tensor([REMOVED_OFFSET, 0.0, 0.0], dtype=torch.float64,
                                                                   device=env.device)
        for obj, adr in self._props:
            q[:, adr:adr + 3] = m.object_pos[start, obj].double() + away
            q[:, adr + 3:adr + 7] = m.object_quat[start, obj].double()
        if self._fixed_props.numel():
            pos = self._fixed_pos[None].expand(n, -1, -1) + away[:, None, :]
            env.sim.set_param(WorldParam.BODY_POS, pos, env_ids=env_ids, index=self._fixed_props)
        env.reset_ctrl[:, env.actuator_ids] = q[:, self._joint_q]
        _publish(env)

    def _augment(self, env: Any, env_ids: torch.Tensor) -> None:
        """Draw the worlds' augmentations (``motion.augment``) and set their clip offsets."""
        m = env.motion
        d = draw_augmentation(m.augment, env_ids.numel(), m.active_pairs, has_paired=m.num_segments > 1,
                              generator=env.generator)
        m.augment_stats.add(d)
        m.flip[env_ids], m.off[env_ids] = d.flip, d.off
        m.removed[env_ids], m.stand_still[env_ids] = d.removed, d.stand_still
        m.offset[env_ids] = d.segment * m.num_frames
        m.label_offset[env_ids] = d.label_segment * m.num_frames


class TrackingReward:
    """exp(-err^2 / std^2) of one tracking error: ``kind`` in anchor_pos, anchor_ori, body_pos,
    body_ori, body_lin_vel, body_ang_vel (body terms relative to the anchor, averaged over bodies).
    The six terms share one ``tracking_state`` per step."""

    KINDS = ERROR_KINDS

    def __init__(self, env: Any, kind: str, std: float) -> None:
        if kind not in self.KINDS:
            raise ConfigError(f"TrackingReward kind must be one of {self.KINDS}, got {kind!r}.")
        self.kind, self.std = kind, std

    def error(self, env: Any) -> torch.Tensor:
        """(N,) the squared error."""
        return tracking_state(env).errors[self.kind]

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.exp(-self.error(env) / self.std**2)


class AnchorTermination:
    """The anchor's height error above ``height`` m, or its orientation error (gravity direction in
    the anchor frame, robot vs reference, norm of the difference) above ``gravity``."""

    def __init__(self, env: Any, height: float = 0.25, gravity: float = 0.8) -> None:
        self.height, self.gravity = height, gravity

    def __call__(self, env: Any) -> torch.Tensor:
        state = tracking_state(env)
        return (state.anchor_height_error > self.height) | (state.gravity_error > self.gravity)


class EndEffectorTermination:
    """Any end effector's height error above ``height`` m."""

    def __init__(self, env: Any, height: float = 0.25) -> None:
        self.height = height

    def __call__(self, env: Any) -> torch.Tensor:
        return (tracking_state(env).end_effector_height_error > self.height).any(dim=1)


def motion_ended(env: Any) -> torch.Tensor:
    """The world has reached the clip's last frame (a time-out)."""
    return env.motion.local_time >= env.motion.num_frames - 1


def contact_label_matching(env: Any, sparse_lambda: float | None = None) -> torch.Tensor:
    """r_lm = (TPR + TNR) / 2 of the measured labels against the command, or TPR - lambda FPR."""
    return label_matching(env.contact.labels, env.commands["contact"], sparse_lambda=sparse_lambda)


def root_lin_vel_b(env: Any) -> torch.Tensor:
    """(N, 3) the pelvis's linear velocity in its own frame (privileged: a real robot estimates it)."""
    frames = getattr(env.motion, "_frames", None)
    if frames is None:
        frames = env.motion._frames = BodyFrames(env)
    _, q, lin, _ = frames.get(env)
    pelvis = TRACKED_BODIES.index("pelvis")
    return quat.rotate_inverse(q[:, pelvis], lin[:, pelvis])


class ContactDistanceReward:
    """r_cd: each commanded body's reference contact point (carried by its frame link) pulled toward
    the reference contact point on the commanded part (Gaussian, ``sigma``), minus a linear penalty
    for each non-commanded body within ``margin`` of a part (distances from the scene's distance
    sensors; parts without them count as far)."""

    def __init__(self, env: Any, sigma: float = 0.2, margin: float = 0.05) -> None:
        if not env.motion.has_contact_points:
            raise ConfigError("the contact-distance reward needs a clip with contact points (contact_points_w/_b, "
                              "derived at import when the clip has objects); this clip has none.")
        self.sigma, self.margin = sigma, margin

    def __call__(self, env: Any) -> torch.Tensor:
        to_reference = tracking_state(env).contact_point_distance
        to_part = torch.nan_to_num(env.contact.distances, nan=1.0).clamp(min=0.0)
        return contact_distance(to_reference, to_part, env.commands["contact"], sigma=self.sigma, margin=self.margin)


ALLOWED_CONTACT_LINKS = ("left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")
"""Links whose contacts are never undesired (feet and hands), as in BeyondMimic."""


class UndesiredContacts:
    """The number of robot links (other than ``ALLOWED_CONTACT_LINKS``) touching anything with more
    than ``threshold`` N, not counting a link whose logical contact body is commanded to touch some
    part now (sitting on the seat is wanted, not undesired). Reads the ``linkcontact:<link>``
    sensors of ``contact.spec.add_link_contact_sensors``; ``links`` defaults to all of them."""

    def __init__(self, env: Any, threshold: float = 1.0, links: Sequence[str] | None = None) -> None:
        prefix = "linkcontact:"
        available = [n[len(prefix):] for n in env.sensors.names if n.startswith(prefix)]
        links = list(available if links is None else links)
        missing = [link for link in links if link not in available]
        if missing or not links:
            raise ConfigError(f"UndesiredContacts needs link contact sensors for {missing or 'some links'}; the scene "
                              f"has them for {available} (add them with add_link_contact_sensors).")
        cols = env.sensors.columns([link_contact_sensor_name(link) for link in links]).view(len(links), -1)
        self._force_cols = cols[:, 1:4].flatten()
        self.threshold, self._count = threshold, len(links)
        # each link's logical contact body (its column of the command), or the extra always-False column
        bodies = list(env.contact_sensor.spec.bodies.items()) if env.contact_sensor is not None else []
        owner = {link: i for i, (_, members) in enumerate(bodies) for link in members}
        self._body_of_link = torch.tensor([owner.get(link, len(bodies)) for link in links])

    def __call__(self, env: Any) -> torch.Tensor:
        force = env.sensordata.index_select(1, self._force_cols).view(env.num_envs, self._count, 3).norm(dim=-1)
        touching = force > self.threshold  # (N, L)
        command = env.commands.get("contact")
        if command is not None:
            wanted = torch.cat([command.any(dim=-1), torch.zeros(env.num_envs, 1, dtype=torch.bool, device=env.device)],
                               dim=1)
            touching &= ~wanted[:, self._body_of_link]
        return touching.sum(dim=1).float()


def reference_joints(env: Any) -> torch.Tensor:
    """(N, 2J) the reference joint positions and velocities at each world's frame."""
    m = env.motion
    return torch.cat([m.joint_pos[m.time], m.joint_vel[m.time] * 0.1], dim=1)


def anchor_orientation_error(env: Any) -> torch.Tensor:
    """(N, 6) the reference anchor's orientation (first two rotation columns) in the robot anchor's
    frame: the part of ``anchor_error`` an IMU and the reference give without a state estimator."""
    return tracking_state(env).anchor_observation[:, 3:]


def anchor_error(env: Any) -> torch.Tensor:
    """(N, 9) the reference anchor's position (3) and orientation (first two rotation columns, 6)
    in the robot anchor's frame."""
    return tracking_state(env).anchor_observation


class NoisyContactCommand:
    """(N, B * P) the contact command as 0/1 plus uniform noise in [-noise, noise]."""

    def __init__(self, env: Any, noise: float = 0.1) -> None:
        self.noise = noise

    def __call__(self, env: Any) -> torch.Tensor:
        c = env.commands["contact"].flatten(1).float()
        return c + (torch.rand(c.shape, generator=env.generator, device=env.device) * 2 - 1) * self.noise
