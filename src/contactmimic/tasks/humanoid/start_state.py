"""Reference-state initialization: the clip's state at each new episode's start frame, plus the start
noise, written into the env's reset state (``env.reset_qpos``, ``reset_qvel``, ``reset_ctrl``).

Why a compiled pass: a reset touches 2-3 worlds per step under a falling policy, and the formulas
(root pose and twist noise, the roll-pitch-yaw turn of the root, the body-frame angular velocity,
the props' start poses) took about 30 torch operations, 0.5-0.7 ms a step at that size (dispatch,
not arithmetic). On CPU they are one numba pass over the worlds (no library writes BeyondMimic's
start state); on other devices the same formulas run as torch operations (``write_torch``), and
``tests/test_humanoid_start_state.py`` checks that both write the same state. The noise is drawn by
the caller with the env's generator, in the same order on both paths, so the random stream does not
depend on the device.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import torch

from contactmimic import quat


@dataclass(frozen=True)
class StartIndex:
    """Where the start state goes: qpos and qvel addresses of the root, of the actuated joints (in
    actuator order) and of the free props; ``prop_objects`` are the props' rows in the clip's objects."""

    root_q: int
    root_v: int
    joint_q: torch.Tensor
    joint_v: torch.Tensor
    prop_objects: torch.Tensor
    prop_q: torch.Tensor
    actuators: torch.Tensor
    """The actuators' ctrl columns (their PD targets start at the start pose's joints)."""


def write_torch(
    m,
    index: StartIndex,
    start: torch.Tensor,
    pose: torch.Tensor,
    twist: torch.Tensor,
    joint_noise: torch.Tensor,
    away: torch.Tensor,
    q: torch.Tensor,
    v: torch.Tensor,
    ctrl: torch.Tensor,
) -> None:
    """The start state of frames ``start`` (n,) of motion state ``m`` with root pose noise ``pose``
    (n, 6: x, y, z, roll, pitch, yaw, world frame), twist noise (n, 6), joint noise (n, J) and the
    props moved by ``away`` (n, 3), into ``q`` (n, nq), ``v`` (n, nv) and ``ctrl`` (n, nu)."""
    rq, rv = index.root_q, index.root_v
    q[:, rq : rq + 3] = m.root_pos[start].double() + pose[:, :3]
    root_quat = quat.mul(rpy_quat(pose[:, 3:]), m.root_quat[start].double())  # turned in the world frame
    q[:, rq + 3 : rq + 7] = root_quat
    q[:, index.joint_q] = m.joint_pos[start].double() + joint_noise
    v[:, rv : rv + 3] = m.root_lin_vel[start].double() + twist[:, :3]
    # a free joint's angular velocity is in the body frame
    v[:, rv + 3 : rv + 6] = quat.rotate_inverse(root_quat, m.root_ang_vel[start].double() + twist[:, 3:])
    v[:, index.joint_v] = m.joint_vel[start].double()
    for obj, adr in zip(index.prop_objects.tolist(), index.prop_q.tolist(), strict=True):
        q[:, adr : adr + 3] = m.object_pos[start, obj].double() + away
        q[:, adr + 3 : adr + 7] = m.object_quat[start, obj].double()
    ctrl[:, index.actuators] = q[:, index.joint_q]


def write_kernel(
    m,
    index: StartIndex,
    start: torch.Tensor,
    pose: torch.Tensor,
    twist: torch.Tensor,
    joint_noise: torch.Tensor,
    away: torch.Tensor,
    q: torch.Tensor,
    v: torch.Tensor,
    ctrl: torch.Tensor,
) -> None:
    """``write_torch`` as one compiled pass over CPU views of the same memory: 15 us for 3 worlds
    against 306 us for the torch formulas (timed beside two trainings)."""
    _start_kernel(
        start.numpy(),
        m.root_pos.numpy(),
        m.root_quat.numpy(),
        m.joint_pos.numpy(),
        m.root_lin_vel.numpy(),
        m.root_ang_vel.numpy(),
        m.joint_vel.numpy(),
        m.object_pos.numpy(),
        m.object_quat.numpy(),
        pose.numpy(),
        twist.numpy(),
        joint_noise.numpy(),
        away.numpy(),
        index.root_q,
        index.root_v,
        index.joint_q.numpy(),
        index.joint_v.numpy(),
        index.prop_objects.numpy(),
        index.prop_q.numpy(),
        index.actuators.numpy(),
        q.numpy(),
        v.numpy(),
        ctrl.numpy(),
    )


def rpy_quat(rpy: torch.Tensor) -> torch.Tensor:
    """(n, 4) wxyz of extrinsic x-y-z rotations by the angles ``rpy`` (n, 3) in radians."""
    half = 0.5 * rpy
    c, s = torch.cos(half), torch.sin(half)
    zero = torch.zeros_like(c[:, 0])
    qx = torch.stack([c[:, 0], s[:, 0], zero, zero], dim=-1)
    qy = torch.stack([c[:, 1], zero, s[:, 1], zero], dim=-1)
    qz = torch.stack([c[:, 2], zero, zero, s[:, 2]], dim=-1)
    return quat.mul(qz, quat.mul(qy, qx))


@numba.njit(cache=True, inline="always")
def _mul(aw, ax, ay, az, bw, bx, by, bz):  # pragma: no cover - compiled
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@numba.njit(cache=True)
def _start_kernel(
    start,
    root_pos,
    root_quat,
    joint_pos,
    root_lin,
    root_ang,
    joint_vel,
    obj_pos,
    obj_quat,
    pose,
    twist,
    joint_noise,
    away,
    root_q,
    root_v,
    joint_q,
    joint_v,
    prop_objects,
    prop_q,
    actuators,
    q,
    v,
    ctrl,
):  # pragma: no cover - compiled; tested against write_torch
    for i in range(start.shape[0]):
        f = start[i]
        for k in range(3):
            q[i, root_q + k] = np.float64(root_pos[f, k]) + pose[i, k]
        c0, s0 = np.cos(0.5 * pose[i, 3]), np.sin(0.5 * pose[i, 3])
        c1, s1 = np.cos(0.5 * pose[i, 4]), np.sin(0.5 * pose[i, 4])
        c2, s2 = np.cos(0.5 * pose[i, 5]), np.sin(0.5 * pose[i, 5])
        yw, yx, yy, yz = _mul(c1, 0.0, s1, 0.0, c0, s0, 0.0, 0.0)
        tw, tx, ty, tz = _mul(c2, 0.0, 0.0, s2, yw, yx, yy, yz)
        w, x, y, z = _mul(
            tw,
            tx,
            ty,
            tz,
            np.float64(root_quat[f, 0]),
            np.float64(root_quat[f, 1]),
            np.float64(root_quat[f, 2]),
            np.float64(root_quat[f, 3]),
        )
        q[i, root_q + 3], q[i, root_q + 4], q[i, root_q + 5], q[i, root_q + 6] = w, x, y, z
        for k in range(joint_q.shape[0]):
            q[i, joint_q[k]] = np.float64(joint_pos[f, k]) + joint_noise[i, k]
            v[i, joint_v[k]] = np.float64(joint_vel[f, k])
            ctrl[i, actuators[k]] = q[i, joint_q[k]]
        for k in range(3):
            v[i, root_v + k] = np.float64(root_lin[f, k]) + twist[i, k]
        # a free joint's angular velocity is in the body frame: conj(q) rotates it there
        wx, wy, wz = (
            np.float64(root_ang[f, 0]) + twist[i, 3],
            np.float64(root_ang[f, 1]) + twist[i, 4],
            np.float64(root_ang[f, 2]) + twist[i, 5],
        )
        ux, uy, uz = -x, -y, -z
        t0, t1, t2 = 2.0 * (uy * wz - uz * wy), 2.0 * (uz * wx - ux * wz), 2.0 * (ux * wy - uy * wx)
        v[i, root_v + 3] = wx + w * t0 + (uy * t2 - uz * t1)
        v[i, root_v + 4] = wy + w * t1 + (uz * t0 - ux * t2)
        v[i, root_v + 5] = wz + w * t2 + (ux * t1 - uy * t0)
        for p in range(prop_objects.shape[0]):
            o, adr = prop_objects[p], prop_q[p]
            for k in range(3):
                q[i, adr + k] = np.float64(obj_pos[f, o, k]) + away[i, k]
            for k in range(4):
                q[i, adr + 3 + k] = np.float64(obj_quat[f, o, k])
