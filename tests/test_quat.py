"""Quaternion helpers against MuJoCo's own."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from contactmimic import quat


def _random_quats(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quaternion_helpers_match_mujoco():
    a, b = _random_quats(20, 0), _random_quats(20, 1)
    v = np.random.default_rng(2).normal(size=(20, 3))
    for i in range(20):
        ab, rv = np.zeros(4), np.zeros(3)
        mujoco.mju_mulQuat(ab, a[i], b[i])
        mujoco.mju_rotVecQuat(rv, v[i], a[i])
        np.testing.assert_allclose(quat.mul(torch.tensor(a[i]), torch.tensor(b[i])).numpy(), ab, atol=1e-12)
        np.testing.assert_allclose(quat.rotate(torch.tensor(a[i]), torch.tensor(v[i])).numpy(), rv, atol=1e-12)
        back = quat.rotate_inverse(torch.tensor(a[i]), torch.tensor(rv)).numpy()
        np.testing.assert_allclose(back, v[i], atol=1e-12)
    q = torch.tensor([math.cos(0.3), 0.0, 0.0, math.sin(0.3)], dtype=torch.float64)  # 0.6 rad about z
    tilt = torch.tensor([math.cos(0.2), math.sin(0.2), 0.0, 0.0], dtype=torch.float64)
    torch.testing.assert_close(quat.yaw(quat.mul(q, tilt)), q)
    assert abs(quat.angle_between(q, quat.mul(q, tilt)).item() - 0.4) < 1e-12
