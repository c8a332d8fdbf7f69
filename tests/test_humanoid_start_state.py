"""Reference-state initialization (``tasks/humanoid/start_state.py``): the compiled CPU pass against
the torch formulas on random frames and noise, the noiseless start by hand, and the fixed props'
removal written only on change yet always where each world's draw puts them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.motion.augment import NO_AUGMENTATION, REMOVED_OFFSET, AugmentCfg
from contactmimic.motion.library import library_clip
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.sim.backend import WorldParam
from contactmimic.tasks.humanoid import start_state
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.config import tracking_env_cfg

CLIPS = {"pick_up_box": lambda: library_clip("pick_up_box"), "sit-chair": sitting_clip}
"""A free prop (the box) and a fixed one (the chair)."""


def _env(motion: str, augment=NO_AUGMENTATION, n: int = 5) -> ContactEnv:
    cfg = tracking_env_cfg(CLIPS[motion], randomize=False, augment=augment)
    return ContactEnv(with_sim(cfg, num_envs=n, num_threads=1))


def _buffers(env, n):
    return (
        env.default_qpos.repeat(n, 1),
        torch.zeros(n, env.model.nv, dtype=torch.float64),
        env.default_ctrl.repeat(n, 1),
    )


@pytest.mark.parametrize("motion", ["pick_up_box", "sit-chair"])
def test_kernel_writes_what_the_torch_formulas_write(motion):
    env = _env(motion)
    command = motion_command(env)
    index, m = command._start_index, command.state
    gen = torch.Generator().manual_seed(3)
    n = 7
    start = torch.randint(0, m.num_frames, (n,), generator=gen)
    widths = torch.tensor([0.05, 0.05, 0.01, 0.4, 0.4, 3.0])  # yaw across the circle: every turn's sign
    pose = (torch.rand(n, 6, generator=gen, dtype=torch.float64) * 2 - 1) * widths
    twist = torch.rand(n, 6, generator=gen, dtype=torch.float64) * 2 - 1
    joints = (torch.rand(n, len(index.joint_q), generator=gen, dtype=torch.float64) * 2 - 1) * 0.1
    away = (torch.rand(n, generator=gen) < 0.5).double()[:, None] * torch.tensor([REMOVED_OFFSET, 0.0, 0.0])
    fast, slow = _buffers(env, n), _buffers(env, n)
    start_state.write_kernel(m, index, start, pose, twist, joints, away, *fast)
    start_state.write_torch(m, index, start, pose, twist, joints, away, *slow)
    for a, b in zip(fast, slow, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-12)
    if motion == "pick_up_box":
        assert len(index.prop_q), "pick_up_box's box is a free prop: its start pose is part of the check"
    env.close()


def test_noiseless_start_is_the_clip_frame():
    env = _env("pick_up_box")
    command = motion_command(env)
    index, m = command._start_index, command.state
    start = torch.tensor([0, 40, m.num_frames - 1])
    zeros = torch.zeros(3, 6, dtype=torch.float64)
    q, v, ctrl = _buffers(env, 3)
    start_state.write_kernel(
        m,
        index,
        start,
        zeros,
        zeros,
        torch.zeros(3, len(index.joint_q), dtype=torch.float64),
        torch.zeros(3, 3, dtype=torch.float64),
        q,
        v,
        ctrl,
    )
    r = index.root_q
    torch.testing.assert_close(q[:, r : r + 3], m.root_pos[start].double())
    torch.testing.assert_close(q[:, r + 3 : r + 7], m.root_quat[start].double())
    torch.testing.assert_close(q[:, index.joint_q], m.joint_pos[start].double())
    torch.testing.assert_close(v[:, index.joint_v], m.joint_vel[start].double())
    torch.testing.assert_close(ctrl[:, index.actuators], m.joint_pos[start].double())
    box = index.prop_q[0].item()
    torch.testing.assert_close(q[:, box : box + 3], m.object_pos[start, index.prop_objects[0]].double())
    env.close()


def test_fixed_props_follow_every_worlds_removal_draw():
    """The chair is written only when a world's removal changes; after any sequence of resets each
    world's chair is where its own latest draw puts it."""
    only_remove = dict.fromkeys(("flip", "mask", "paired", "swap", "stand_still"), 0.0)
    env = _env("sit-chair", AugmentCfg(remove=0.5, **only_remove), n=8)
    command = motion_command(env)
    chair = env.model.body("chair").id
    seen = set()
    for i in range(6):
        env.reset(torch.arange(i % 2, 8, 1 + i % 3))
        removed = command.state.removed.numpy()
        x = env.sim.get_param(WorldParam.BODY_POS)[:, chair, 0].numpy() - env.model.body_pos[chair, 0]
        np.testing.assert_allclose(x, np.where(removed, REMOVED_OFFSET, 0.0), atol=1e-12)
        seen |= set(removed.tolist())
    assert seen == {True, False}
    env.close()
