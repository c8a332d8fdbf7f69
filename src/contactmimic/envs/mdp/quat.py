"""Batched quaternion helpers in torch (wxyz, unit): what tracking terms need, nothing more."""

from __future__ import annotations

import torch


def mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], dim=-1)


_CONJ = {}


def conj(q: torch.Tensor) -> torch.Tensor:
    key = (q.dtype, q.device)
    if key not in _CONJ:
        _CONJ[key] = torch.tensor([1.0, -1.0, -1.0, -1.0], dtype=q.dtype, device=q.device)
    return q * _CONJ[key]


def rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """v rotated by q (broadcasting over leading dims)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(u, v, dim=-1)
    return v + w * t + torch.cross(u, t, dim=-1)


def rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return rotate(conj(q), v)


def yaw(q: torch.Tensor) -> torch.Tensor:
    """The heading-only part of q (rotation about world z)."""
    w, x, y, z = q.unbind(-1)
    angle = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    zero = torch.zeros_like(angle)
    return torch.stack([torch.cos(angle / 2), zero, zero, torch.sin(angle / 2)], dim=-1)


def angle_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The rotation angle (rad, in [0, pi]) from a to b."""
    d = mul(conj(a), b)
    return 2 * torch.atan2(d[..., 1:].norm(dim=-1), d[..., 0].abs())


def angle_between_chord(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The rotation angle (rad, in [0, pi]) from unit a to unit b, from the chord between them.

    Same value as ``angle_between`` for unit quaternions in about a third of the tensor operations,
    and as precise near zero (the chord is computed from differences, not from a dot product near 1):
    the shorter of |a - b| and |a + b| is 2 sin(angle / 4).
    """
    chord = torch.minimum((a - b).norm(dim=-1), (a + b).norm(dim=-1))
    return 4.0 * torch.asin((0.5 * chord).clamp(max=1.0))


def to_matrix(q: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4)."""
    w, x, y, z = q.unbind(-1)
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    return torch.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
                        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
                        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], dim=-1).unflatten(-1, (3, 3))
