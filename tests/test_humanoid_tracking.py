"""The fast tracking geometry (``tasks/humanoid/tracking.py``: the compiled CPU pass and the torch
path) against the direct quaternion formulas (BeyondMimic's definitions written with
``quat.mul``/``rotate``/``yaw``), on random robot states."""

from __future__ import annotations

import math

import pytest
import torch

from contactmimic import quat
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.config import sit_env_cfg
from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES, BodyFrames, _kernel_state, _torch_state


def _slow_state(env):
    """The reference formulas: heading frames by yaw quaternions, errors by quaternion products."""
    m = motion_command(env).state
    pos, q, lin, ang = BodyFrames(env).get(env)
    t, a = m.time, m.anchor
    rpos, rq, rlin, rang = m.body_pos[t], m.body_quat[t], m.body_lin_vel[t], m.body_ang_vel[t]

    def relative(p, o):
        heading = quat.yaw(o[:, a]).unsqueeze(1).expand_as(o)
        return quat.rotate_inverse(heading, p - p[:, a : a + 1]), quat.mul(quat.conj(heading), o)

    p, o = relative(pos, q)
    rp, ro = relative(rpos, rq)
    errors = {
        "anchor_pos": (pos[:, a] - rpos[:, a]).square().sum(-1),
        "anchor_ori": quat.angle_between(q[:, a], rq[:, a]).square(),
        "body_pos": (p - rp).square().sum(-1).mean(-1),
        "body_ori": quat.angle_between(o, ro).square().mean(-1),
        "body_lin_vel": (lin - rlin).square().sum(-1).mean(-1),
        "body_ang_vel": (ang - rang).square().sum(-1).mean(-1),
    }
    down = torch.tensor([0.0, 0.0, -1.0]).expand(env.num_envs, 3)
    gravity = (quat.rotate_inverse(q[:, a], down)[:, 2] - quat.rotate_inverse(rq[:, a], down)[:, 2]).abs()
    rel_q = quat.mul(quat.conj(q[:, a]), rq[:, a])
    obs = torch.cat(
        [
            quat.rotate_inverse(q[:, a], rpos[:, a] - pos[:, a]),
            quat.rotate(rel_q, torch.tensor([1.0, 0.0, 0.0]).expand(env.num_envs, 3)),
            quat.rotate(rel_q, torch.tensor([0.0, 1.0, 0.0]).expand(env.num_envs, 3)),
        ],
        dim=1,
    )
    return errors, gravity, obs


@pytest.fixture(scope="module")
def env():
    env = ContactEnv(with_sim(sit_env_cfg(seed=3), num_envs=16, num_threads=1))
    yield env
    env.close()


def test_fast_geometry_matches_the_quaternion_formulas(env):
    gen = torch.Generator().manual_seed(0)
    for _ in range(3):
        # random actions drive the robots away from their references (some fall, some are reset)
        for _ in range(10):
            env.step(torch.rand(16, 29, generator=gen) * 2 - 1)
        # and a random yaw of the whole robot, so heading differences cover the circle
        qpos = env.sim.qpos.clone()
        yaw = torch.rand(16, generator=gen, dtype=torch.float64) * 2 * math.pi - math.pi
        turn = torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], dim=-1)
        qpos[:, 3:7] = quat.mul(turn, qpos[:, 3:7])
        env.sim.reset(torch.arange(16), qpos=qpos, qvel=env.sim.qvel.clone(), ctrl=env.sim.ctrl.clone())
        env.sync_sensors()
        errors, gravity, obs = _slow_state(env)
        compiled, torch_path = _kernel_state(env, BodyFrames(env)), _torch_state(env, BodyFrames(env))
        torch.testing.assert_close(
            compiled.contact_point_distance, torch_path.contact_point_distance, atol=1e-5, rtol=1e-5
        )
        for fast in (compiled, torch_path):  # CPU, other devices
            assert float(fast.errors["body_pos"].max()) > 0.01 and float(fast.errors["body_ori"].max()) > 0.01
            for kind, value in errors.items():
                torch.testing.assert_close(fast.errors[kind], value, atol=2e-5, rtol=1e-4, msg=kind)
            torch.testing.assert_close(fast.gravity_error, gravity, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(fast.anchor_observation, obs, atol=1e-5, rtol=1e-5)


def test_chord_angle_matches_the_product_angle():
    gen = torch.Generator().manual_seed(1)
    a = torch.nn.functional.normalize(torch.randn(1000, 4, generator=gen, dtype=torch.float64), dim=-1)
    b = torch.nn.functional.normalize(torch.randn(1000, 4, generator=gen, dtype=torch.float64), dim=-1)
    torch.testing.assert_close(quat.angle_between_chord(a, b), quat.angle_between(a, b))
    torch.testing.assert_close(quat.angle_between_chord(a, -a), torch.zeros(1000, dtype=torch.float64))
    # precise for tiny angles, where a dot-product formula (acos near 1) is not
    tiny = torch.tensor([[math.cos(5e-7), math.sin(5e-7), 0.0, 0.0]], dtype=torch.float32)
    one = torch.tensor([[1.0, 0.0, 0.0, 0.0]])
    assert quat.angle_between_chord(one, tiny).item() == pytest.approx(1e-6, rel=1e-3)


def test_to_matrix_matches_mujoco():
    import mujoco
    import numpy as np

    gen = torch.Generator().manual_seed(2)
    q = torch.nn.functional.normalize(torch.randn(20, 4, generator=gen, dtype=torch.float64), dim=-1)
    expected = np.zeros((20, 9))
    for i in range(20):
        mujoco.mju_quat2Mat(expected[i], q[i].numpy())
    torch.testing.assert_close(quat.to_matrix(q).reshape(20, 9), torch.from_numpy(expected))


def test_contact_targets_on_a_free_box_follow_the_box():
    """pick_up_box: move world 0's box by d and turn world 1's by 90 degrees about z; the targets on
    the box move with it (R_new R_ref^T (p - x_ref) + x_new, by hand), those on the table do not."""
    from contactmimic.registry import make_env_cfg

    env = ContactEnv(make_env_cfg("motion-pick_up_box", num_envs=2, num_threads=1, randomize=False))
    env.reset()
    env.step(torch.zeros(2, env.num_actions))
    m = motion_command(env).state
    parts = list(env.contact_sensor.spec.parts)
    box, top = parts.index("box/box"), parts.index("table/top")
    assert m.free_parts == (box,)
    adr = m.free_part_qpos[0]
    t = m.time
    o = m.object_names.index("box")
    x_ref, q_ref = m.object_pos[t, o].double(), m.object_quat[t, o].double()
    qpos = env.sim.qpos.clone()
    d = torch.tensor([0.1, -0.2, 0.05], dtype=qpos.dtype)
    turn = torch.tensor([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)], dtype=qpos.dtype)
    qpos[:, adr : adr + 3], qpos[:, adr + 3 : adr + 7] = x_ref, q_ref  # the box where the reference has it,
    qpos[0, adr : adr + 3] += d  # then world 0's shifted by d
    qpos[1, adr + 3 : adr + 7] = quat.mul(turn, q_ref[1])  # and world 1's turned
    env.sim.reset(torch.arange(2), qpos=qpos, qvel=env.sim.qvel.clone(), ctrl=env.sim.ctrl.clone())
    env.sync_sensors()
    x_new, q_new = env.sim.qpos[:, adr : adr + 3].double(), env.sim.qpos[:, adr + 3 : adr + 7].double()
    pos, q, _, _ = BodyFrames(env).get(env)
    links = m.contact_links
    body_points = {
        p: quat.rotate(q[:, links].double(), m.contact_points_b[t][:, :, p].double()) + pos[:, links].double()
        for p in (box, top)
    }  # (2, C, 3) the bodies' points nearest each part
    p_w = m.contact_points_w[t][:, :, box].double()
    c = p_w.shape[1]
    local = quat.rotate_inverse(q_ref[:, None].expand(-1, c, 4), p_w - x_ref[:, None])
    target = quat.rotate(q_new[:, None].expand(-1, c, 4), local) + x_new[:, None]
    torch.testing.assert_close(target[0], p_w[0] + d, atol=1e-5, rtol=0)  # a pure shift moves them by d
    assert float((target[1] - p_w[1]).norm(dim=-1).max()) > 0.05  # the turn moved the points
    expected = (body_points[box] - target).norm(dim=-1).float()
    on_table = (body_points[top] - m.contact_points_w[t][:, :, top].double()).norm(dim=-1).float()
    for state in (_kernel_state(env, BodyFrames(env)), _torch_state(env, BodyFrames(env))):
        torch.testing.assert_close(state.contact_point_distance[:, :, box], expected, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(state.contact_point_distance[:, :, top], on_table, atol=1e-5, rtol=1e-5)
    env.close()


def test_the_critic_senses_the_free_box_in_the_anchor_frame():
    from contactmimic.registry import make_env_cfg
    from contactmimic.tasks.humanoid.mdp import FreePropPose

    for task in ("motion-pick_up_box", "motion-pick_up_box-keypoint"):
        env = ContactEnv(make_env_cfg(task, num_envs=2, num_threads=1, randomize=False))
        env.reset()
        term = FreePropPose(env)
        adr = term.addresses[0]
        pose = term(env)
        pos, q, _, _ = BodyFrames(env).get(env)
        torso = TRACKED_BODIES.index("torso_link")
        box = env.sim.qpos[:, adr : adr + 3].float()
        torch.testing.assert_close(pose[:, :3], quat.rotate_inverse(q[:, torso], box - pos[:, torso]))
        # turning the box turns the observed columns by the same angle
        qpos = env.sim.qpos.clone()
        turn = torch.tensor([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)], dtype=qpos.dtype)
        qpos[:, adr + 3 : adr + 7] = quat.mul(turn, qpos[:, adr + 3 : adr + 7])
        env.sim.reset(torch.arange(2), qpos=qpos, qvel=env.sim.qvel.clone(), ctrl=env.sim.ctrl.clone())
        env.sync_sensors()
        before, after = pose[:, 3:6], term(env)[:, 3:6]
        cos = (before * after).sum(-1)
        torch.testing.assert_close(cos, torch.zeros(2), atol=1e-5, rtol=0)  # the x column turned 90 degrees
        assert "free_prop_pose" in env.cfg.observations["critic"].terms
        assert "free_prop_pose" not in env.cfg.observations["actor"].terms  # the policy deploys without a tracker
        env.close()


def test_the_free_box_position_term_by_hand():
    """``object_std``: exp(-|p - p_ref|^2 / std^2) of the box, where the command asks for contact with
    it; zero where it does not. World 0's box at the reference, world 1's 0.1 m off (exp(-1) at std 0.1)."""
    from contactmimic.errors import ConfigError
    from contactmimic.motion.augment import AugmentCfg
    from contactmimic.registry import make_env_cfg
    from contactmimic.tasks.humanoid.mdp import FreePropPositionReward

    env = ContactEnv(
        make_env_cfg(
            "motion-pick_up_box",
            num_envs=2,
            num_threads=1,
            randomize=False,
            object_std=0.1,
            augment=AugmentCfg(condition="original-on"),
        )
    )
    assert "object_pos" in env.cfg.rewards
    env.reset()
    command = motion_command(env)
    m = command.state
    box = list(env.contact_sensor.spec.parts).index("box/box")
    held = int(torch.nonzero(m.labels[:, :, box].any(dim=1))[0, 0]) + 20  # a frame that holds the box
    command.set_time(torch.full((2,), held))
    assert env.commands["contact"][:, :, box].any(dim=1).all()
    adr, o = m.free_part_qpos[0], m.object_names.index("box")
    qpos = env.sim.qpos.clone()
    qpos[:, adr : adr + 3] = m.object_pos[m.time, o].double()
    qpos[1, adr + 2] += 0.1
    env.sim.reset(torch.arange(2), qpos=qpos, qvel=env.sim.qvel.clone(), ctrl=env.sim.ctrl.clone())
    term = FreePropPositionReward(env, std=0.1)
    torch.testing.assert_close(term(env), torch.tensor([1.0, math.exp(-1.0)]), atol=1e-5, rtol=0)
    env.commands["contact"][1] = False  # world 1 told not to touch it: nothing to gain from the box
    torch.testing.assert_close(term(env), torch.tensor([1.0, 0.0]), atol=1e-5, rtol=0)
    env.close()
    with pytest.raises(ConfigError, match="no free prop"):
        make_env_cfg("motion-wipe_whiteboard", num_envs=1, num_threads=1, object_std=0.1)
