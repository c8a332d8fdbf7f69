"""The per-step geometry of motion tracking: robot and reference frames, the six tracking errors, the
anchor's observation and the termination quantities, computed once per step and shared by every term.

Why its own module, in this form: the terms of the tracking task read the same frames of the same
bodies, and at 64 worlds x 14 bodies each torch operation costs more in dispatch (about 5 us) than
in arithmetic. Written with quaternion products (``quat.mul``, ``rotate``, ``yaw``) the six errors,
the anchor observation and the terminations took about 300 operations a step, a quarter of the
env's own cost. Here the robot's anchor orientation becomes a matrix once; errors relative to the
anchor's heading use the identity |H1^-1 a - H2^-1 b| = |a - H1 H2^-1 b| (and its quaternion
analogue), so only one rotation about z, by the heading difference, is applied to the reference;
orientation errors use the chord between quaternions. ``tests/test_humanoid_tracking.py`` checks
every quantity against the direct quaternion formulas.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from contactmimic.envs.mdp import quat

TRACKED_BODIES = ("pelvis", "left_hip_roll_link", "left_knee_link", "left_ankle_roll_link", "right_hip_roll_link",
                  "right_knee_link", "right_ankle_roll_link", "torso_link", "left_shoulder_roll_link",
                  "left_elbow_link", "left_wrist_yaw_link", "right_shoulder_roll_link", "right_elbow_link",
                  "right_wrist_yaw_link")
END_EFFECTORS = ("left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")
ERROR_KINDS = ("anchor_pos", "anchor_ori", "body_pos", "body_ori", "body_lin_vel", "body_ang_vel")

_FLIP_SIGN = torch.tensor([-1.0, -1.0, 1.0, 1.0])  # z (x) q = flip(q) * this, for the unit z quaternion
_FLIP_SIGN_NP = _FLIP_SIGN.numpy().astype(np.float32)


class BodyFrames:
    """Robot poses and velocities of the tracked bodies from frame sensors: (N, B, 3|4)."""

    def __init__(self, env: Any, bodies: Sequence[str] = TRACKED_BODIES) -> None:
        kinds = ("framepos", "framequat", "framelinvel", "frameangvel")
        self._cols = env.sensors.columns([f"{k}:{b}" for k in kinds for b in bodies])
        self._cols_np = self._cols.numpy()
        self.count = len(bodies)

    def get(self, env: Any) -> tuple[torch.Tensor, ...]:
        n, b = env.num_envs, self.count
        pos, q, lin, ang = torch.split(env.sensordata.index_select(1, self._cols), [3 * b, 4 * b, 3 * b, 3 * b], dim=1)
        return pos.view(n, b, 3), q.view(n, b, 4), lin.view(n, b, 3), ang.view(n, b, 3)

    def get_numpy(self, env: Any) -> tuple[np.ndarray, ...]:
        n, b = env.num_envs, self.count
        flat = env.sensordata.numpy()[:, self._cols_np]
        return (flat[:, :3 * b].reshape(n, b, 3), flat[:, 3 * b:7 * b].reshape(n, b, 4),
                flat[:, 7 * b:10 * b].reshape(n, b, 3), flat[:, 10 * b:].reshape(n, b, 3))


@dataclass(frozen=True)
class TrackingState:
    """Everything the tracking terms read, for the current step. Shapes: N worlds, E end effectors."""

    errors: dict[str, torch.Tensor]
    """(N,) squared errors by ``ERROR_KINDS``: anchor position (m^2) and orientation (rad^2); body
    positions and orientations relative to the anchor's heading and body velocities, each averaged
    over the tracked bodies."""
    anchor_height_error: torch.Tensor
    """(N,) |z_robot - z_reference| of the anchor (m)."""
    gravity_error: torch.Tensor
    """(N,) norm of the difference of the gravity direction in the robot's and the reference's anchor frame."""
    end_effector_height_error: torch.Tensor
    """(N, E) |z_robot - z_reference| of each end effector (m)."""
    anchor_observation: torch.Tensor
    """(N, 9) the reference anchor's position (3) and first two rotation columns (6) in the robot
    anchor's frame."""


def _heading_difference(rot_robot: torch.Tensor, rot_ref: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """cos and sin (N,) of yaw(robot anchor) - yaw(reference anchor), from the anchors' x axes."""
    h1, h2 = rot_robot[:, :2, 0], rot_ref[:, :2, 0]
    norm = (h1.norm(dim=-1) * h2.norm(dim=-1)).clamp(min=1e-9)
    cos = (h1 * h2).sum(-1) / norm
    sin = (h1[:, 1] * h2[:, 0] - h1[:, 0] * h2[:, 1]) / norm
    return cos, sin


def compute_tracking_state(env: Any, frames: BodyFrames) -> TrackingState:
    """The tracking geometry now, without caching (``tracking_state`` caches it): in numpy on CPU,
    in torch on other devices."""
    if env.sensordata.device.type == "cpu":
        return _numpy_state(env, frames)
    return _torch_state(env, frames)


def _torch_state(env: Any, frames: BodyFrames) -> TrackingState:
    m = env.motion
    n, a, t = env.num_envs, m.anchor, m.time
    pos, q, lin, ang = frames.get(env)
    rpos, rq, rlin, rang = (x.index_select(0, t) for x in (m.body_pos, m.body_quat, m.body_lin_vel, m.body_ang_vel))
    rot = quat.to_matrix(q[:, a])  # (N, 3, 3) robot anchor
    rot_ref = m.anchor_rot[t]  # (N, 3, 3) reference anchor
    cos, sin = _heading_difference(rot, rot_ref)
    zero, one = torch.zeros_like(cos), torch.ones_like(cos)
    heading = torch.stack([cos, -sin, zero, sin, cos, zero, zero, zero, one], dim=-1).view(n, 3, 3)
    # body positions relative to the anchor, compared in the robot anchor's heading frame
    rel, rel_ref = pos - pos[:, a:a + 1], rpos - rpos[:, a:a + 1]
    body_pos = (rel - rel_ref @ heading.transpose(1, 2)).square().sum(-1).mean(-1)
    # orientations: the reference turned by the heading difference (a rotation about z by delta)
    half_cos = ((1 + cos) * 0.5).clamp(min=0.0).sqrt()
    half_sin = torch.copysign(((1 - cos) * 0.5).clamp(min=0.0).sqrt(), sin)
    turned = half_cos[:, None, None] * rq + half_sin[:, None, None] * (rq.flip(-1) * _FLIP_SIGN)
    body_ori = quat.angle_between_chord(q, turned).square().mean(-1)
    errors = {"anchor_pos": (pos[:, a] - rpos[:, a]).square().sum(-1),
              "anchor_ori": quat.angle_between_chord(q[:, a], rq[:, a]).square(),
              "body_pos": body_pos,
              "body_ori": body_ori,
              "body_lin_vel": (lin - rlin).square().sum(-1).mean(-1),
              "body_ang_vel": (ang - rang).square().sum(-1).mean(-1)}
    # R^T (0, 0, -1) is minus the third row of R
    gravity_error = (rot_ref[:, 2] - rot[:, 2]).norm(dim=-1)
    local = rot.transpose(1, 2) @ torch.stack([rpos[:, a] - pos[:, a], rot_ref[:, :, 0], rot_ref[:, :, 1]], dim=-1)
    ee = m.end_effectors
    return TrackingState(errors=errors, anchor_height_error=(pos[:, a, 2] - rpos[:, a, 2]).abs(),
                         gravity_error=gravity_error,
                         end_effector_height_error=(pos[:, ee, 2] - rpos[:, ee, 2]).abs(),
                         anchor_observation=local.transpose(1, 2).reshape(n, 9))


def _matrix_np(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4), as ``quat.to_matrix``."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    out = np.empty((*q.shape[:-1], 3, 3), dtype=q.dtype)
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    out[..., 2, 0], out[..., 2, 1], out[..., 2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)
    return out


def _chord_angle_np(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """As ``quat.angle_between_chord``."""
    chord = np.minimum(np.sqrt(np.square(a - b).sum(-1)), np.sqrt(np.square(a + b).sum(-1)))
    return 4.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))


def _numpy_state(env: Any, frames: BodyFrames) -> TrackingState:
    """The same quantities as ``_torch_state`` with numpy on CPU views of the same memory: at these
    sizes a numpy operation costs a quarter of a torch one (1.5 us against 5-30 us here), so this
    path takes about 0.7 ms a step where the torch one takes 1.8 ms (64 worlds)."""
    m = env.motion
    n, a, t = env.num_envs, m.anchor, m.time.numpy()
    pos, q, lin, ang = frames.get_numpy(env)
    rpos, rq, rlin, rang = (x.numpy()[t] for x in (m.body_pos, m.body_quat, m.body_lin_vel, m.body_ang_vel))
    rot, rot_ref = _matrix_np(q[:, a]), m.anchor_rot.numpy()[t]
    h1, h2 = rot[:, :2, 0], rot_ref[:, :2, 0]
    norm = np.maximum(np.sqrt(np.square(h1).sum(-1) * np.square(h2).sum(-1)), 1e-9)
    cos = (h1 * h2).sum(-1) / norm
    sin = (h1[:, 1] * h2[:, 0] - h1[:, 0] * h2[:, 1]) / norm
    rel, rel_ref = pos - pos[:, a:a + 1], rpos - rpos[:, a:a + 1]
    x_ref = cos[:, None] * rel_ref[..., 0] - sin[:, None] * rel_ref[..., 1]
    y_ref = sin[:, None] * rel_ref[..., 0] + cos[:, None] * rel_ref[..., 1]
    body_pos = (np.square(rel[..., 0] - x_ref) + np.square(rel[..., 1] - y_ref)
                + np.square(rel[..., 2] - rel_ref[..., 2])).mean(-1)
    half_cos = np.sqrt(np.maximum((1 + cos) * 0.5, 0.0))
    half_sin = np.copysign(np.sqrt(np.maximum((1 - cos) * 0.5, 0.0)), sin)
    turned = half_cos[:, None, None] * rq + half_sin[:, None, None] * (rq[..., ::-1] * _FLIP_SIGN_NP)
    errors = {"anchor_pos": np.square(pos[:, a] - rpos[:, a]).sum(-1),
              "anchor_ori": np.square(_chord_angle_np(q[:, a], rq[:, a])),
              "body_pos": body_pos,
              "body_ori": np.square(_chord_angle_np(q, turned)).mean(-1),
              "body_lin_vel": np.square(lin - rlin).sum(-1).mean(-1),
              "body_ang_vel": np.square(ang - rang).sum(-1).mean(-1)}
    gravity_error = np.sqrt(np.square(rot_ref[:, 2] - rot[:, 2]).sum(-1))
    local = rot.transpose(0, 2, 1) @ np.stack([rpos[:, a] - pos[:, a], rot_ref[:, :, 0], rot_ref[:, :, 1]], axis=-1)
    ee = m.end_effectors.numpy()
    f = torch.from_numpy
    return TrackingState(errors={k: f(np.ascontiguousarray(v)) for k, v in errors.items()},
                         anchor_height_error=f(np.abs(pos[:, a, 2] - rpos[:, a, 2])),
                         gravity_error=f(gravity_error),
                         end_effector_height_error=f(np.abs(pos[:, ee, 2] - rpos[:, ee, 2])),
                         anchor_observation=f(np.ascontiguousarray(local.transpose(0, 2, 1)).reshape(n, 9)))


def tracking_state(env: Any) -> TrackingState:
    """The tracking geometry of this step, computed on the first call after the robot's state
    (``sensordata``) or the reference clocks change, then shared by every term."""
    m = env.motion
    stamp = (env.sensordata._version, m.time._version)
    cached = getattr(m, "_tracking", None)
    if cached is not None and cached[0] == stamp:
        return cached[1]
    frames = getattr(m, "_frames", None)
    if frames is None:
        frames = m._frames = BodyFrames(env)
    state = compute_tracking_state(env, frames)
    m._tracking = (stamp, state)
    return state
