"""The per-step geometry of motion tracking: robot and reference frames, the six tracking errors, the
anchor's observation and the termination quantities, computed once per step and shared by every term.

Why its own module, in this form: the terms of the tracking task read the same frames of the same
bodies, and at 64 worlds x 14 bodies each torch operation costs more in dispatch (5-30 us here) than
in arithmetic. Written with quaternion products (``quat.mul``, ``rotate``, ``yaw``) the six errors,
the anchor observation and the terminations took about 300 operations and 2 ms a step, a quarter of
the env's own cost. Errors relative to the anchor's heading use the identity
|H1^-1 a - H2^-1 b| = |a - H1 H2^-1 b| (and its quaternion analogue), so only one rotation about z,
by the heading difference, is applied to the reference; orientation errors use the chord between
quaternions. On CPU the whole computation is one compiled pass (numba: no library offers these
BeyondMimic quantities, and numpy array operations still cost 5-10 us each); on other devices the
same formulas run as torch operations. ``tests/test_humanoid_tracking.py`` checks both against the
direct quaternion formulas.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import torch

from contactmimic import quat

TRACKED_BODIES = (
    "pelvis",
    "left_hip_roll_link",
    "left_knee_link",
    "left_ankle_roll_link",
    "right_hip_roll_link",
    "right_knee_link",
    "right_ankle_roll_link",
    "torso_link",
    "left_shoulder_roll_link",
    "left_elbow_link",
    "left_wrist_yaw_link",
    "right_shoulder_roll_link",
    "right_elbow_link",
    "right_wrist_yaw_link",
)
END_EFFECTORS = ("left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")
ERROR_KINDS = ("anchor_pos", "anchor_ori", "body_pos", "body_ori", "body_lin_vel", "body_ang_vel")

_FLIP_SIGN = torch.tensor([-1.0, -1.0, 1.0, 1.0])  # z (x) q = flip(q) * this, for the unit z quaternion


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
        return (
            flat[:, : 3 * b].reshape(n, b, 3),
            flat[:, 3 * b : 7 * b].reshape(n, b, 4),
            flat[:, 7 * b : 10 * b].reshape(n, b, 3),
            flat[:, 10 * b :].reshape(n, b, 3),
        )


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
    """(N,) |z component of gravity in the reference's anchor frame - the same in the robot's| (mjlab's
    orientation termination: it ignores heading and reads how far the anchor tilted from the
    reference's tilt)."""
    end_effector_height_error: torch.Tensor
    """(N, E) |z_robot - z_reference| of each end effector (m)."""
    anchor_observation: torch.Tensor
    """(N, 9) the reference anchor's position (3) and first two rotation columns (6) in the robot
    anchor's frame."""
    contact_point_distance: torch.Tensor
    """(N, C, P) distance (m) from each contact body's reference contact point (carried by its frame
    link) to the reference contact point on each part; (N, 0, 0) when the clip has no contact points."""


def contact_targets(env: Any, m) -> tuple[torch.Tensor, torch.Tensor]:
    """The reference contact points on the parts, in the world, and the row of them each world reads:
    without free props the clip's (F, C, P, 3) at each world's frame; with them (N, C, P, 3), one row
    per world, the free props' points carried from their frame (``MotionState.contact_points_o``)
    by the prop's simulated pose, so a box the robot moved takes its targets along."""
    if not m.free_parts:
        return m.contact_points_w, m.time
    t = m.time
    targets = m.contact_points_w.index_select(0, t).clone()
    local = m.contact_points_o.index_select(0, t)
    qpos = env.sim.qpos
    for p, adr in zip(m.free_parts, m.free_part_qpos, strict=True):
        pos, rot = qpos[:, adr : adr + 3].to(targets.dtype), qpos[:, adr + 3 : adr + 7].to(targets.dtype)
        c = targets.shape[1]
        targets[:, :, p] = quat.rotate(rot[:, None].expand(-1, c, 4), local[:, :, p]) + pos[:, None]
    return targets, torch.arange(env.num_envs, device=targets.device)


def _heading_difference(rot_robot: torch.Tensor, rot_ref: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """cos and sin (N,) of yaw(robot anchor) - yaw(reference anchor), from the anchors' x axes."""
    h1, h2 = rot_robot[:, :2, 0], rot_ref[:, :2, 0]
    norm = (h1.norm(dim=-1) * h2.norm(dim=-1)).clamp(min=1e-9)
    cos = (h1 * h2).sum(-1) / norm
    sin = (h1[:, 1] * h2[:, 0] - h1[:, 0] * h2[:, 1]) / norm
    return cos, sin


def compute_tracking_state(env: Any, frames: BodyFrames) -> TrackingState:
    """The tracking geometry now, without caching (``tracking_state`` caches it): one compiled
    pass on CPU, torch operations on other devices."""
    if env.sensordata.device.type == "cpu":
        return _kernel_state(env, frames)
    return _torch_state(env, frames)


def _torch_state(env: Any, frames: BodyFrames) -> TrackingState:
    m = env.command_manager.term("motion").state
    n, a, t = env.num_envs, m.anchor, m.time
    pos, q, lin, ang = frames.get(env)
    rpos, rq, rlin, rang = (x.index_select(0, t) for x in (m.body_pos, m.body_quat, m.body_lin_vel, m.body_ang_vel))
    rot = quat.to_matrix(q[:, a])  # (N, 3, 3) robot anchor
    rot_ref = m.anchor_rot[t]  # (N, 3, 3) reference anchor
    cos, sin = _heading_difference(rot, rot_ref)
    zero, one = torch.zeros_like(cos), torch.ones_like(cos)
    heading = torch.stack([cos, -sin, zero, sin, cos, zero, zero, zero, one], dim=-1).view(n, 3, 3)
    # body positions relative to the anchor, compared in the robot anchor's heading frame
    rel, rel_ref = pos - pos[:, a : a + 1], rpos - rpos[:, a : a + 1]
    body_pos = (rel - rel_ref @ heading.transpose(1, 2)).square().sum(-1).mean(-1)
    # orientations: the reference turned by the heading difference (a rotation about z by delta)
    half_cos = ((1 + cos) * 0.5).clamp(min=0.0).sqrt()
    half_sin = torch.copysign(((1 - cos) * 0.5).clamp(min=0.0).sqrt(), sin)
    turned = half_cos[:, None, None] * rq + half_sin[:, None, None] * (rq.flip(-1) * _FLIP_SIGN.to(rq.device))
    body_ori = quat.angle_between_chord(q, turned).square().mean(-1)
    errors = {
        "anchor_pos": (pos[:, a] - rpos[:, a]).square().sum(-1),
        "anchor_ori": quat.angle_between_chord(q[:, a], rq[:, a]).square(),
        "body_pos": body_pos,
        "body_ori": body_ori,
        "body_lin_vel": (lin - rlin).square().sum(-1).mean(-1),
        "body_ang_vel": (ang - rang).square().sum(-1).mean(-1),
    }
    # R^T (0, 0, -1) is minus the third row of R
    gravity_error = (rot_ref[:, 2, 2] - rot[:, 2, 2]).abs()
    local = rot.transpose(1, 2) @ torch.stack([rpos[:, a] - pos[:, a], rot_ref[:, :, 0], rot_ref[:, :, 1]], dim=-1)
    ee = m.end_effectors
    links = m.contact_links
    targets, rows = contact_targets(env, m)
    points_b, points_w = m.contact_points_b.index_select(0, t), targets.index_select(0, rows)  # (N, C, P, 3)
    link_q = q[:, links].unsqueeze(2).expand(*points_b.shape[:3], 4)
    contact_point_distance = (quat.rotate(link_q, points_b) + pos[:, links].unsqueeze(2) - points_w).norm(dim=-1)
    return TrackingState(
        errors=errors,
        anchor_height_error=(pos[:, a, 2] - rpos[:, a, 2]).abs(),
        gravity_error=gravity_error,
        end_effector_height_error=(pos[:, ee, 2] - rpos[:, ee, 2]).abs(),
        anchor_observation=local.transpose(1, 2).reshape(n, 9),
        contact_point_distance=contact_point_distance,
    )


@numba.njit(cache=True, fastmath=False)
def _tracking_kernel(
    pos,
    q,
    lin,
    ang,
    clip_pos,
    clip_quat,
    clip_lin,
    clip_ang,
    clip_anchor_rot,
    time,
    a,
    ee,
    links,
    clip_points_b,
    points_w,
    point_rows,
    errors,
    height,
    gravity,
    ee_height,
    obs,
    point_distance,
):  # pragma: no cover - compiled; tested via _kernel_state
    """One pass over worlds and bodies; the reference of world i is frame ``time[i]`` of the clip
    arrays (F, B, .), its contact targets row ``point_rows[i]`` of ``points_w``. Writes (N, 6)
    errors, (N,) anchor height and gravity errors, (N, E) end-effector height errors, (N, 9) anchor
    observations and (N, C, P) contact point distances. Float64 inside."""
    n, b = pos.shape[0], pos.shape[1]
    rot = np.empty((3, 3))
    for i in range(n):
        f = time[i]
        rpos, rq, rlin, rang, rot_ref = clip_pos[f], clip_quat[f], clip_lin[f], clip_ang[f], clip_anchor_rot[f]
        w, x, y, z = q[i, a, 0], q[i, a, 1], q[i, a, 2], q[i, a, 3]
        rot[0, 0], rot[0, 1], rot[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        rot[1, 0], rot[1, 1], rot[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        rot[2, 0], rot[2, 1], rot[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        h1x, h1y, h2x, h2y = rot[0, 0], rot[1, 0], rot_ref[0, 0], rot_ref[1, 0]
        norm = max(np.sqrt((h1x * h1x + h1y * h1y) * (h2x * h2x + h2y * h2y)), 1e-9)
        cos, sin = (h1x * h2x + h1y * h2y) / norm, (h1y * h2x - h1x * h2y) / norm
        half_cos = np.sqrt(max((1 + cos) * 0.5, 0.0))
        half_sin = np.sqrt(max((1 - cos) * 0.5, 0.0))
        if sin < 0 or (sin == 0 and np.signbit(sin)):
            half_sin = -half_sin
        body_pos = body_ori = body_lin = body_ang = 0.0
        for j in range(b):
            rx, ry, rz = rpos[j, 0] - rpos[a, 0], rpos[j, 1] - rpos[a, 1], rpos[j, 2] - rpos[a, 2]
            ex = pos[i, j, 0] - pos[i, a, 0] - (cos * rx - sin * ry)
            ey = pos[i, j, 1] - pos[i, a, 1] - (sin * rx + cos * ry)
            ez = pos[i, j, 2] - pos[i, a, 2] - rz
            body_pos += ex * ex + ey * ey + ez * ez
            tw = half_cos * rq[j, 0] - half_sin * rq[j, 3]
            tx = half_cos * rq[j, 1] - half_sin * rq[j, 2]
            ty = half_cos * rq[j, 2] + half_sin * rq[j, 1]
            tz = half_cos * rq[j, 3] + half_sin * rq[j, 0]
            angle = _chord_angle(q[i, j, 0], q[i, j, 1], q[i, j, 2], q[i, j, 3], tw, tx, ty, tz)
            body_ori += angle * angle
            for k in range(3):
                dl, da = lin[i, j, k] - rlin[j, k], ang[i, j, k] - rang[j, k]
                body_lin += dl * dl
                body_ang += da * da
        dx, dy, dz = rpos[a, 0] - pos[i, a, 0], rpos[a, 1] - pos[i, a, 1], rpos[a, 2] - pos[i, a, 2]
        angle = _chord_angle(q[i, a, 0], q[i, a, 1], q[i, a, 2], q[i, a, 3], rq[a, 0], rq[a, 1], rq[a, 2], rq[a, 3])
        errors[i, 0], errors[i, 1] = dx * dx + dy * dy + dz * dz, angle * angle
        errors[i, 2], errors[i, 3], errors[i, 4], errors[i, 5] = body_pos / b, body_ori / b, body_lin / b, body_ang / b
        height[i] = abs(dz)
        gravity[i] = abs(rot_ref[2, 2] - rot[2, 2])
        for e in range(ee.shape[0]):
            ee_height[i, e] = abs(pos[i, ee[e], 2] - rpos[ee[e], 2])
        row = point_rows[i]
        for c in range(links.shape[0]):  # contact points: the body's, carried by its link, to the part's
            j = links[c]
            w, x, y, z = q[i, j, 0], q[i, j, 1], q[i, j, 2], q[i, j, 3]
            for p in range(clip_points_b.shape[2]):
                u, v, s = clip_points_b[f, c, p, 0], clip_points_b[f, c, p, 1], clip_points_b[f, c, p, 2]
                px = pos[i, j, 0] + (1 - 2 * (y * y + z * z)) * u + 2 * (x * y - w * z) * v + 2 * (x * z + w * y) * s
                py = pos[i, j, 1] + 2 * (x * y + w * z) * u + (1 - 2 * (x * x + z * z)) * v + 2 * (y * z - w * x) * s
                pz = pos[i, j, 2] + 2 * (x * z - w * y) * u + 2 * (y * z + w * x) * v + (1 - 2 * (x * x + y * y)) * s
                dx2 = px - points_w[row, c, p, 0]
                dy2 = py - points_w[row, c, p, 1]
                dz2 = pz - points_w[row, c, p, 2]
                point_distance[i, c, p] = np.sqrt(dx2 * dx2 + dy2 * dy2 + dz2 * dz2)
        for r in range(3):  # R^T [d, ref x axis, ref y axis]
            obs[i, r] = rot[0, r] * dx + rot[1, r] * dy + rot[2, r] * dz
            obs[i, 3 + r] = rot[0, r] * rot_ref[0, 0] + rot[1, r] * rot_ref[1, 0] + rot[2, r] * rot_ref[2, 0]
            obs[i, 6 + r] = rot[0, r] * rot_ref[0, 1] + rot[1, r] * rot_ref[1, 1] + rot[2, r] * rot_ref[2, 1]


@numba.njit(cache=True, inline="always")
def _chord_angle(aw, ax, ay, az, bw, bx, by, bz):  # pragma: no cover - compiled
    minus = np.sqrt((aw - bw) ** 2 + (ax - bx) ** 2 + (ay - by) ** 2 + (az - bz) ** 2)
    plus = np.sqrt((aw + bw) ** 2 + (ax + bx) ** 2 + (ay + by) ** 2 + (az + bz) ** 2)
    return 4.0 * np.arcsin(min(0.5 * min(minus, plus), 1.0))


def _kernel_state(env: Any, frames: BodyFrames) -> TrackingState:
    """The same quantities as ``_torch_state``, from one compiled pass (numba) over CPU views of
    the same memory: about 0.14 ms a step for 64 worlds (most of it gathering the sensor columns and
    wrapping the outputs), against 1.0-1.4 ms for the torch operations and 0.7 ms for the same
    formulas as numpy array operations (each costs 5-10 us here)."""
    m = env.command_manager.term("motion").state
    n, t = env.num_envs, m.time.numpy()
    pos, q, lin, ang = frames.get_numpy(env)
    ee = m.end_effectors.numpy()
    errors = np.empty((n, len(ERROR_KINDS)), np.float32)
    height, gravity = np.empty(n, np.float32), np.empty(n, np.float32)
    ee_height, obs = np.empty((n, len(ee)), np.float32), np.empty((n, 9), np.float32)
    targets, rows = contact_targets(env, m)
    points_b, points_w = m.contact_points_b.numpy(), targets.numpy()
    point_distance = np.empty((n, points_b.shape[1], points_b.shape[2]), np.float32)
    _tracking_kernel(
        pos,
        q,
        lin,
        ang,
        m.body_pos.numpy(),
        m.body_quat.numpy(),
        m.body_lin_vel.numpy(),
        m.body_ang_vel.numpy(),
        m.anchor_rot.numpy(),
        t,
        m.anchor,
        ee,
        m.contact_links.numpy(),
        points_b,
        points_w,
        rows.numpy(),
        errors,
        height,
        gravity,
        ee_height,
        obs,
        point_distance,
    )
    f = torch.from_numpy
    return TrackingState(
        errors={k: f(errors[:, i].copy()) for i, k in enumerate(ERROR_KINDS)},
        anchor_height_error=f(height),
        gravity_error=f(gravity),
        end_effector_height_error=f(ee_height),
        anchor_observation=f(obs),
        contact_point_distance=f(point_distance),
    )


def tracking_state(env: Any) -> TrackingState:
    """The tracking geometry of this step, computed on the first call after the robot's state
    (``env.sensor_version``) or the reference clocks (the motion command's ``clock``) change, then
    shared by every term."""
    command = env.command_manager.term("motion")
    stamp = (env.sensor_version, command.clock)
    cached = command.tracking_cache
    if cached is not None and cached[0] == stamp:
        return cached[1]
    state = compute_tracking_state(env, command.frames)
    command.tracking_cache = (stamp, state)
    return state
