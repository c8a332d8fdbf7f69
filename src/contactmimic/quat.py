"""Batched quaternion helpers (wxyz, unit) for torch tensors and numpy arrays alike: the one home of
quaternion math in the project (tracking terms, the Warp backend's static-geom poses, importers,
the sim-to-sim runner, the baselines).

Why one array-generic module: the same product and rotation formulas were written five times, in
torch and in numpy; the formulas are elementwise, so each function works on either kind of array
(the result has the input's kind) and ``(..., 4)`` leading dimensions broadcast. It sits on the
ground floor beside ``errors`` and ``atomic`` so that every layer, ``sim/`` included, may use it.
"""

from __future__ import annotations

import math

import numpy as np
import torch

Array = torch.Tensor | np.ndarray


def _stack(parts: list, like: Array) -> Array:
    return torch.stack(parts, dim=-1) if isinstance(like, torch.Tensor) else np.stack(parts, axis=-1)


def _cross(a: Array, b: Array) -> Array:
    return torch.cross(a, b, dim=-1) if isinstance(a, torch.Tensor) else np.cross(a, b)


def _norm(a: Array) -> Array:
    return a.norm(dim=-1) if isinstance(a, torch.Tensor) else np.linalg.norm(a, axis=-1)


def _atan2(y: Array, x: Array) -> Array:
    return torch.atan2(y, x) if isinstance(y, torch.Tensor) else np.arctan2(y, x)


def mul(a: Array, b: Array) -> Array:
    """The Hamilton product a b (apply b, then a)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        a,
    )


_CONJ: dict = {}


def conj(q: Array) -> Array:
    """The conjugate (the inverse of a unit quaternion)."""
    if not isinstance(q, torch.Tensor):
        return q * np.array([1.0, -1.0, -1.0, -1.0])
    key = (q.dtype, q.device)
    if key not in _CONJ:
        _CONJ[key] = torch.tensor([1.0, -1.0, -1.0, -1.0], dtype=q.dtype, device=q.device)
    return q * _CONJ[key]


def rotate(q: Array, v: Array) -> Array:
    """v (..., 3) rotated by q (..., 4), broadcasting over leading dims."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def rotate_inverse(q: Array, v: Array) -> Array:
    return rotate(conj(q), v)


def yaw(q: torch.Tensor) -> torch.Tensor:
    """The heading-only part of q (rotation about world z)."""
    w, x, y, z = q.unbind(-1)
    angle = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    zero = torch.zeros_like(angle)
    return torch.stack([torch.cos(angle / 2), zero, zero, torch.sin(angle / 2)], dim=-1)


def angle_between(a: Array, b: Array) -> Array:
    """The rotation angle (rad, in [0, pi]) from a to b."""
    d = mul(conj(a), b)
    return 2 * _atan2(_norm(d[..., 1:]), abs(d[..., 0]))


def angle_between_chord(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The rotation angle (rad, in [0, pi]) from unit a to unit b, from the chord between them.

    Same value as ``angle_between`` for unit quaternions in about a third of the tensor operations,
    and as precise near zero (the chord is computed from differences, not from a dot product near 1):
    the shorter of |a - b| and |a + b| is 2 sin(angle / 4).
    """
    chord = torch.minimum((a - b).norm(dim=-1), (a + b).norm(dim=-1))
    return 4.0 * torch.asin((0.5 * chord).clamp(max=1.0))


def to_matrix(q: Array) -> Array:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    rows = _stack(
        [
            1 - 2 * (yy + zz),
            2 * (xy - wz),
            2 * (xz + wy),
            2 * (xy + wz),
            1 - 2 * (xx + zz),
            2 * (yz - wx),
            2 * (xz - wy),
            2 * (yz + wx),
            1 - 2 * (xx + yy),
        ],
        q,
    )
    return rows.reshape(*rows.shape[:-1], 3, 3)


def slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions (..., 4) at fractions ``s`` (...,) (numpy)."""
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[..., None] < 0, -q1, q1)
    dot = np.abs(dot).clip(-1.0, 1.0)
    theta = np.arccos(dot)
    small = theta < 1e-6
    sin = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1 - s, np.sin((1 - s) * theta) / sin)
    w1 = np.where(small, s, np.sin(s * theta) / sin)
    out = w0[..., None] * q0 + w1[..., None] * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def angular_velocity(quat: np.ndarray, fps: float) -> np.ndarray:
    """World-frame angular velocity (T, ..., 3) of a quaternion trajectory (T, ..., 4), forward
    differences (the last frame repeats the one before) (numpy)."""
    dq = mul(quat[1:], conj(quat[:-1]))
    dq = np.where(dq[..., :1] < 0, -dq, dq)
    vec = dq[..., 1:]
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(norm, dq[..., :1])
    omega = np.where(norm > 1e-12, vec / np.maximum(norm, 1e-12) * angle, 2 * vec) * fps
    return np.concatenate([omega, omega[-1:]], axis=0)


def from_axis_angle(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    """(4,) the rotation by ``angle`` (rad) about the unit ``axis``."""
    half = 0.5 * angle
    return np.array([math.cos(half), *(math.sin(half) * np.asarray(axis, dtype=float))])


def from_rpy(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """(4,) wxyz of extrinsic x-y-z rotations (degrees): yaw about z after pitch about y after roll."""
    out = np.array([1.0, 0.0, 0.0, 0.0])
    for axis, deg in (((0, 0, 1), yaw), ((0, 1, 0), pitch), ((1, 0, 0), roll)):
        out = mul(out, from_axis_angle(axis, math.radians(deg)))
    return out
