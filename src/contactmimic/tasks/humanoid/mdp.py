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

from contactmimic.contact.rewards import contact_distance, label_matching
from contactmimic.envs.mdp import quat
from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip

ANCHOR = "torso_link"
TRACKED_BODIES = ("pelvis", "left_hip_roll_link", "left_knee_link", "left_ankle_roll_link", "right_hip_roll_link",
                  "right_knee_link", "right_ankle_roll_link", "torso_link", "left_shoulder_roll_link",
                  "left_elbow_link", "left_wrist_yaw_link", "right_shoulder_roll_link", "right_elbow_link",
                  "right_wrist_yaw_link")
END_EFFECTORS = ("left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")


class MotionState:
    """The clip as tensors, and each world's frame index."""

    def __init__(self, env: Any, clip: MotionClip) -> None:
        robot_joints = [mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_JOINT, int(env.model.actuator_trnid[i, 0]))
                        for i in env.actuator_ids.tolist()]
        cols = clip.joint_index(robot_joints)
        missing = [b for b in TRACKED_BODIES if b not in clip.body_names]
        if missing:
            raise ConfigError(f"the clip lacks tracked bodies {missing}.")
        rows = [clip.body_names.index(b) for b in TRACKED_BODIES]
        f = lambda x: torch.as_tensor(x, dtype=torch.float32)  # noqa: E731
        self.num_frames = clip.num_frames
        self.root_pos, self.root_quat = f(clip.root_pos), f(clip.root_quat)
        self.joint_pos, self.joint_vel = f(clip.joint_pos[:, cols]), f(clip.joint_vel[:, cols])
        self.body_pos, self.body_quat = f(clip.body_pos_w[:, rows]), f(clip.body_quat_w[:, rows])
        self.body_lin_vel, self.body_ang_vel = f(clip.body_lin_vel_w[:, rows]), f(clip.body_ang_vel_w[:, rows])
        self.root_lin_vel, self.root_ang_vel = f(clip.body_lin_vel_w[:, 0]), f(clip.body_ang_vel_w[:, 0])
        self.anchor = TRACKED_BODIES.index(ANCHOR)
        self.labels = torch.as_tensor(clip.contact_labels, dtype=torch.bool)
        self.time = torch.zeros(env.num_envs, dtype=torch.long)
        """(N,) each world's current frame of the clip."""


class MotionReference:
    """Startup event: ``env.motion`` from ``clip`` (a MotionClip or a zero-argument factory)."""

    def __init__(self, env: Any, clip) -> None:
        clip = clip() if callable(clip) else clip
        env.motion = MotionState(env, clip)
        if env.contact_sensor is not None:
            shape = (env.num_envs, env.contact_sensor.num_bodies, env.contact_sensor.num_parts)
            if tuple(env.motion.labels.shape[1:]) != shape[1:]:
                raise ConfigError(f"clip labels {tuple(env.motion.labels.shape[1:])} do not match the scene's "
                                  f"contact bodies x parts {shape[1:]}.")
            env.commands["contact"] = torch.zeros(shape, dtype=torch.bool)

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        pass


def _publish(env: Any) -> None:
    if "contact" in env.commands:
        env.commands["contact"][:] = env.motion.labels[env.motion.time]


def advance_motion(env: Any, env_ids: torch.Tensor) -> None:
    """Every step: the worlds' clocks move one frame (they stop at the clip's last frame)."""
    m = env.motion
    m.time[env_ids] = (m.time[env_ids] + 1).clamp(max=m.num_frames - 1)
    _publish(env)


class ResetToReference:
    """Reset event: start each world at a frame drawn uniformly from the clip (all but the last
    ``margin_frames``), in the reference state plus uniform noise on the root and joints."""

    def __init__(self, env: Any, pos_noise: float = 0.02, joint_noise: float = 0.05, margin_frames: int = 10) -> None:
        model = env.model
        free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
        self._root_q, self._root_v = int(model.jnt_qposadr[free]), int(model.jnt_dofadr[free])
        joints = [int(model.actuator_trnid[i, 0]) for i in env.actuator_ids.tolist()]
        self._joint_q = torch.tensor([int(model.jnt_qposadr[j]) for j in joints])
        self._joint_v = torch.tensor([int(model.jnt_dofadr[j]) for j in joints])
        self._pos_noise, self._joint_noise, self._margin = pos_noise, joint_noise, margin_frames

    def __call__(self, env: Any, env_ids: torch.Tensor) -> None:
        m = env.motion
        n = env_ids.numel()
        high = max(m.num_frames - self._margin, 1)
        start = torch.randint(0, high, (n,), generator=env.generator)
        m.time[env_ids] = start
        def noise(scale: float, *shape: int) -> torch.Tensor:
            return (torch.rand(shape, generator=env.generator, dtype=torch.float64) * 2 - 1) * scale

        q, v = env.reset_qpos, env.reset_qvel
        q[:, self._root_q:self._root_q + 3] = m.root_pos[start].double() + noise(self._pos_noise, n, 3)
        q[:, self._root_q + 3:self._root_q + 7] = m.root_quat[start].double()
        q[:, self._joint_q] = m.joint_pos[start].double() + noise(self._joint_noise, n, len(self._joint_q))
        v[:, self._root_v:self._root_v + 3] = m.root_lin_vel[start].double()
        # a free joint's angular velocity is in the body frame
        v[:, self._root_v + 3:self._root_v + 6] = quat.rotate_inverse(m.root_quat[start],
                                                                       m.root_ang_vel[start]).double()
        v[:, self._joint_v] = m.joint_vel[start].double()
        env.reset_ctrl[:, env.actuator_ids] = q[:, self._joint_q]
        _publish(env)


class BodyFrames:
    """Robot poses and velocities of the tracked bodies from frame sensors: (N, B, 3|4).

    Several terms read the same frames every step; the gathered tensors are cached on the env until
    ``sensordata`` changes (torch's version counter of the tensor moves with every copy into it).
    """

    def __init__(self, env: Any, bodies: Sequence[str] = TRACKED_BODIES) -> None:
        idx = env.sensors
        kinds = ("framepos", "framequat", "framelinvel", "frameangvel")
        self._cols = idx.columns([f"{k}:{b}" for k in kinds for b in bodies])
        self._key = tuple(bodies)
        self.count = len(bodies)

    def get(self, env: Any) -> tuple[torch.Tensor, ...]:
        cache = env.__dict__.setdefault("_body_frames_cache", {})
        version = env.sensordata._version
        hit = cache.get(self._key)
        if hit is not None and hit[0] == version:
            return hit[1]
        n, b = env.num_envs, self.count
        flat = env.sensordata[:, self._cols]
        pos, q, lin, ang = torch.split(flat, [3 * b, 4 * b, 3 * b, 3 * b], dim=1)
        out = (pos.view(n, b, 3), q.view(n, b, 4), lin.view(n, b, 3), ang.view(n, b, 3))
        cache[self._key] = (version, out)
        return out


def _reference(env: Any) -> tuple[torch.Tensor, ...]:
    """The reference poses and velocities at each world's frame (cached until the clocks move)."""
    m = env.motion
    version = m.time._version
    if getattr(m, "_cache_version", None) != version:
        t = m.time
        m._cache = (m.body_pos[t], m.body_quat[t], m.body_lin_vel[t], m.body_ang_vel[t])
        m._cache_version = version
    return m._cache


def _relative_to_anchor(pos, q, anchor: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Body positions and orientations in the anchor's heading frame (yaw only)."""
    heading = quat.yaw(q[:, anchor]).unsqueeze(1).expand_as(q)
    rel = quat.rotate_inverse(heading, pos - pos[:, anchor:anchor + 1])
    return rel, quat.mul(quat.conj(heading), q)


class TrackingReward(BodyFrames):
    """exp(-err^2 / std^2) of one tracking error: ``kind`` in anchor_pos, anchor_ori, body_pos,
    body_ori, body_lin_vel, body_ang_vel (body terms relative to the anchor, averaged over bodies)."""

    KINDS = ("anchor_pos", "anchor_ori", "body_pos", "body_ori", "body_lin_vel", "body_ang_vel")

    def __init__(self, env: Any, kind: str, std: float) -> None:
        if kind not in self.KINDS:
            raise ConfigError(f"TrackingReward kind must be one of {self.KINDS}, got {kind!r}.")
        super().__init__(env)
        self.kind, self.std = kind, std

    def error(self, env: Any) -> torch.Tensor:
        return self.errors(env)[self.kind]

    def errors(self, env: Any) -> dict[str, torch.Tensor]:
        """All six squared errors (N,), computed once per step and shared by the six terms."""
        m = env.motion
        stamp = (env.sensordata._version, m.time._version)
        cached = getattr(m, "_errors", None)
        if cached is not None and cached[0] == stamp:
            return cached[1]
        pos, q, lin, ang = self.get(env)
        rpos, rq, rlin, rang = _reference(env)
        a = m.anchor
        p, o = _relative_to_anchor(pos, q, a)
        rp, ro = _relative_to_anchor(rpos, rq, a)
        out = {"anchor_pos": (pos[:, a] - rpos[:, a]).square().sum(-1),
               "anchor_ori": quat.angle_between(q[:, a], rq[:, a]).square(),
               "body_pos": (p - rp).square().sum(-1).mean(-1),
               "body_ori": quat.angle_between(o, ro).square().mean(-1),
               "body_lin_vel": (lin - rlin).square().sum(-1).mean(-1),
               "body_ang_vel": (ang - rang).square().sum(-1).mean(-1)}
        m._errors = (stamp, out)
        return out

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.exp(-self.error(env) / self.std**2)


class AnchorTermination(BodyFrames):
    """The anchor's height error above ``height`` m, or its orientation error (gravity direction in
    the anchor frame, robot vs reference, norm of the difference) above ``gravity``."""

    def __init__(self, env: Any, height: float = 0.25, gravity: float = 0.8) -> None:
        super().__init__(env)
        self.height, self.gravity = height, gravity

    def __call__(self, env: Any) -> torch.Tensor:
        pos, q, _, _ = self.get(env)
        rpos, rq, _, _ = _reference(env)
        a = env.motion.anchor
        down = torch.tensor([0.0, 0.0, -1.0])
        g = quat.rotate_inverse(q[:, a], down.expand(env.num_envs, 3))
        rg = quat.rotate_inverse(rq[:, a], down.expand(env.num_envs, 3))
        return ((pos[:, a, 2] - rpos[:, a, 2]).abs() > self.height) | ((g - rg).norm(dim=-1) > self.gravity)


class EndEffectorTermination(BodyFrames):
    """Any end effector's height error above ``height`` m."""

    def __init__(self, env: Any, height: float = 0.25) -> None:
        super().__init__(env)
        self._ee = torch.tensor([TRACKED_BODIES.index(b) for b in END_EFFECTORS])
        self.height = height

    def __call__(self, env: Any) -> torch.Tensor:
        pos, _, _, _ = self.get(env)
        rpos, _, _, _ = _reference(env)
        return ((pos[:, self._ee, 2] - rpos[:, self._ee, 2]).abs() > self.height).any(dim=1)


def motion_ended(env: Any) -> torch.Tensor:
    """The world has reached the clip's last frame (a time-out)."""
    return env.motion.time >= env.motion.num_frames - 1


def contact_label_matching(env: Any, sparse_lambda: float | None = None) -> torch.Tensor:
    return label_matching(env.contact.labels, env.commands["contact"], sparse_lambda=sparse_lambda)


def contact_proximity(env: Any, sigma: float = 0.2, margin: float = 0.05) -> torch.Tensor:
    """r_cd with the part distances from the distance sensors standing in for the distance to the
    reference contact point (parts without distance sensors count as far)."""
    d = torch.nan_to_num(env.contact.distances, nan=1.0)
    return contact_distance(d.clamp(min=0.0), d, env.commands["contact"], sigma=sigma, margin=margin)


def reference_joints(env: Any) -> torch.Tensor:
    """(N, 2J) the reference joint positions and velocities at each world's frame."""
    m = env.motion
    return torch.cat([m.joint_pos[m.time], m.joint_vel[m.time] * 0.1], dim=1)


class AnchorError(BodyFrames):
    """(N, 9) the reference anchor's position (3) and orientation (first two rotation columns, 6)
    in the robot anchor's frame."""

    def __call__(self, env: Any) -> torch.Tensor:
        pos, q, _, _ = self.get(env)
        rpos, rq, _, _ = _reference(env)
        a = env.motion.anchor
        rel_pos = quat.rotate_inverse(q[:, a], rpos[:, a] - pos[:, a])
        rel_q = quat.mul(quat.conj(q[:, a]), rq[:, a])
        ex = quat.rotate(rel_q, torch.tensor([1.0, 0.0, 0.0]).expand(env.num_envs, 3))
        ey = quat.rotate(rel_q, torch.tensor([0.0, 1.0, 0.0]).expand(env.num_envs, 3))
        return torch.cat([rel_pos, ex, ey], dim=1)


class NoisyContactCommand:
    """(N, B * P) the contact command as 0/1 plus uniform noise in [-noise, noise]."""

    def __init__(self, env: Any, noise: float = 0.1) -> None:
        self.noise = noise

    def __call__(self, env: Any) -> torch.Tensor:
        c = env.commands["contact"].flatten(1).float()
        return c + (torch.rand(c.shape, generator=env.generator) * 2 - 1) * self.noise
