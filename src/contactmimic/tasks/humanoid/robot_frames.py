"""The robot's own frames as its observations read them: the pelvis IMU's quantities (linear and
angular velocity in the pelvis frame, the gravity direction in it) and the critic's privileged
body poses in the torso's frame, computed once per step and shared by the four terms.

Why its own compiled pass: written as quaternion operations (``quat.rotate_inverse``,
``to_matrix``, ``mul``) the four terms took about 25 torch operations and 0.7 ms a step at 64
worlds x 14 bodies, almost all of it dispatch (5-30 us per operation here); the body poses alone
were the env's most expensive observation. On CPU one numba pass over the same memory computes
them (no library offers these frames as one call); on other devices the same formulas run as
torch operations. ``tests/test_humanoid_robot_frames.py`` checks both against each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import torch

from contactmimic import quat
from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES, BodyFrames

PELVIS = TRACKED_BODIES.index("pelvis")
"""The IMU's body: its frame is the one the base velocities and the gravity direction are given in."""
TORSO = TRACKED_BODIES.index("torso_link")
"""The anchor whose frame the privileged body poses are given in (mjlab's tracking anchor)."""


@dataclass(frozen=True)
class RobotFrameState:
    """This step's robot-frame quantities: N worlds, B tracked bodies."""

    lin_vel_b: torch.Tensor
    """(N, 3) the pelvis's linear velocity in its own frame (m/s)."""
    ang_vel_b: torch.Tensor
    """(N, 3) the pelvis's angular velocity in its own frame (rad/s): what the gyro reads."""
    gravity_b: torch.Tensor
    """(N, 3) the unit gravity direction in the pelvis frame."""
    body_pose_b: torch.Tensor
    """(N, B * 9) each tracked body's position (3) and first two rotation columns (6) in the torso's frame."""


def compute_robot_frames(env: Any, frames: BodyFrames) -> RobotFrameState:
    """The robot-frame quantities now, without caching (``robot_frames`` caches them)."""
    if env.sensordata.device.type == "cpu":
        return _kernel_state(env, frames)
    return _torch_state(env, frames)


def _torch_state(env: Any, frames: BodyFrames) -> RobotFrameState:
    pos, q, lin, ang = frames.get(env)
    pelvis = q[:, PELVIS]
    down = torch.zeros_like(lin[:, PELVIS])
    down[:, 2] = -1.0
    anchor_q = q[:, TORSO : TORSO + 1].expand_as(q)
    rel = quat.rotate_inverse(anchor_q, pos - pos[:, TORSO : TORSO + 1])  # (N, B, 3)
    rot = quat.to_matrix(quat.mul(quat.conj(anchor_q), q))  # (N, B, 3, 3)
    pose = torch.cat([rel, rot[..., :2].transpose(-1, -2).flatten(-2)], dim=-1).flatten(1)
    return RobotFrameState(
        lin_vel_b=quat.rotate_inverse(pelvis, lin[:, PELVIS]),
        ang_vel_b=quat.rotate_inverse(pelvis, ang[:, PELVIS]),
        gravity_b=quat.rotate_inverse(pelvis, down),
        body_pose_b=pose,
    )


@numba.njit(cache=True, inline="always")
def _matrix(q, out):  # pragma: no cover - compiled
    """The rotation matrix of unit quaternion ``q`` (wxyz) into ``out`` (3, 3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def _robot_frames_kernel(pos, q, lin, ang, pelvis, torso, imu, pose):  # pragma: no cover - compiled
    """Writes (N, 9) [linear velocity, angular velocity, gravity] in the pelvis frame and (N, B * 9)
    body poses in the torso frame. Float64 inside."""
    n, b = pos.shape[0], pos.shape[1]
    r_pelvis, r_torso, r_body = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for i in range(n):
        _matrix(q[i, pelvis], r_pelvis)
        _matrix(q[i, torso], r_torso)
        for k in range(3):  # R^T v; R^T (0, 0, -1) is minus the third row of R
            imu[i, k] = (
                r_pelvis[0, k] * lin[i, pelvis, 0]
                + r_pelvis[1, k] * lin[i, pelvis, 1]
                + r_pelvis[2, k] * lin[i, pelvis, 2]
            )
            imu[i, 3 + k] = (
                r_pelvis[0, k] * ang[i, pelvis, 0]
                + r_pelvis[1, k] * ang[i, pelvis, 1]
                + r_pelvis[2, k] * ang[i, pelvis, 2]
            )
            imu[i, 6 + k] = -r_pelvis[2, k]
        for j in range(b):
            _matrix(q[i, j], r_body)
            dx = pos[i, j, 0] - pos[i, torso, 0]
            dy = pos[i, j, 1] - pos[i, torso, 1]
            dz = pos[i, j, 2] - pos[i, torso, 2]
            for k in range(3):
                pose[i, 9 * j + k] = r_torso[0, k] * dx + r_torso[1, k] * dy + r_torso[2, k] * dz
                for c in range(2):  # column c of R_torso^T R_body, as row c of the transposed pair
                    pose[i, 9 * j + 3 + 3 * c + k] = (
                        r_torso[0, k] * r_body[0, c] + r_torso[1, k] * r_body[1, c] + r_torso[2, k] * r_body[2, c]
                    )


def _kernel_state(env: Any, frames: BodyFrames) -> RobotFrameState:
    pos, q, lin, ang = frames.get_numpy(env)
    n, b = pos.shape[0], pos.shape[1]
    imu, pose = np.empty((n, 9), np.float32), np.empty((n, b * 9), np.float32)
    _robot_frames_kernel(pos, q, lin, ang, PELVIS, TORSO, imu, pose)
    imu_t = torch.from_numpy(imu)
    return RobotFrameState(
        lin_vel_b=imu_t[:, 0:3], ang_vel_b=imu_t[:, 3:6], gravity_b=imu_t[:, 6:9], body_pose_b=torch.from_numpy(pose)
    )


def robot_frames(env: Any) -> RobotFrameState:
    """This step's robot-frame quantities, computed on the first call after the robot's state
    (``env.sensor_version``) changes, then shared by every term."""
    command = env.command_manager.term("motion")
    cached = command.robot_frames_cache
    if cached is not None and cached[0] == env.sensor_version:
        return cached[1]
    state = compute_robot_frames(env, command.frames)
    command.robot_frames_cache = (env.sensor_version, state)
    return state
