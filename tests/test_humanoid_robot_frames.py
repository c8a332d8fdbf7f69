"""The robot-frame observations (``tasks/humanoid/robot_frames.py``: the compiled CPU pass and the
torch path) against direct formulas written with rotation matrices, on random robot states."""

from __future__ import annotations

import math

import pytest
import torch

from contactmimic import quat
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.tasks.humanoid import mdp as hmdp
from contactmimic.tasks.humanoid.config import sit_env_cfg
from contactmimic.tasks.humanoid.robot_frames import PELVIS, TORSO, _kernel_state, _torch_state
from contactmimic.tasks.humanoid.tracking import BodyFrames


@pytest.fixture(scope="module")
def env():
    env = ContactEnv(with_sim(sit_env_cfg(seed=5), num_envs=12, num_threads=1))
    yield env
    env.close()


def _direct(env):
    """R^T v with R the body's rotation matrix; poses as R_torso^T (p - p_torso) and R_torso^T R."""
    pos, q, lin, ang = BodyFrames(env).get(env)
    rot = quat.to_matrix(q)  # (N, B, 3, 3)
    pelvis_t = rot[:, PELVIS].transpose(1, 2)
    imu = [
        pelvis_t @ lin[:, PELVIS, :, None],
        pelvis_t @ ang[:, PELVIS, :, None],
        pelvis_t @ torch.tensor([0.0, 0.0, -1.0])[None, :, None].expand(env.num_envs, 3, 1),
    ]
    torso_t = rot[:, TORSO : TORSO + 1].transpose(-1, -2)  # (N, 1, 3, 3)
    rel = (torso_t @ (pos - pos[:, TORSO : TORSO + 1])[..., None])[..., 0]
    relative_rot = torso_t @ rot
    pose = torch.cat([rel, relative_rot[..., :, 0], relative_rot[..., :, 1]], dim=-1).flatten(1)
    return [x[..., 0] for x in imu], pose


def test_robot_frames_match_the_matrix_formulas(env):
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        for _ in range(8):  # random actions tumble the robots (and reset some)
            env.step(torch.rand(env.num_envs, env.num_actions, generator=gen) * 2 - 1)
        qpos = env.sim.qpos.clone()  # a random yaw of the whole robot: frames differ from the world's
        yaw = torch.rand(env.num_envs, generator=gen, dtype=torch.float64) * 2 * math.pi - math.pi
        qpos[:, 3:7] = quat.mul(
            torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], dim=-1), qpos[:, 3:7]
        )
        env.sim.reset(torch.arange(env.num_envs), qpos=qpos, qvel=env.sim.qvel.clone(), ctrl=env.sim.ctrl.clone())
        env.sync_sensors()
        (lin, ang, gravity), pose = _direct(env)
        assert float(ang.abs().max()) > 0.1 and float((gravity[:, 2] + 1).abs().max()) > 0.01  # states that test
        for fast in (_kernel_state(env, BodyFrames(env)), _torch_state(env, BodyFrames(env))):
            torch.testing.assert_close(fast.lin_vel_b, lin, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(fast.ang_vel_b, ang, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(fast.gravity_b, gravity, atol=1e-6, rtol=1e-6)
            torch.testing.assert_close(fast.body_pose_b, pose, atol=1e-5, rtol=1e-5)
        # the terms read this step's values, cached until the robot's state changes
        torch.testing.assert_close(hmdp.body_pose_b(env), pose, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(hmdp.projected_gravity_b(env), gravity, atol=1e-6, rtol=1e-6)


def test_the_torso_is_at_its_own_origin(env):
    """By hand: the anchor's own pose in its frame is the origin with identity axes."""
    pose = hmdp.body_pose_b(env).view(env.num_envs, -1, 9)[:, TORSO]
    torch.testing.assert_close(pose, torch.tensor([0, 0, 0, 1, 0, 0, 0, 1, 0.0]).expand_as(pose), atol=1e-5, rtol=0)
