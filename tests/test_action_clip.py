"""The tracking task's ``action_clip``: the raw action clamped before the targets, the action-rate term
and the last-action observation see it (by hand: an action of 100 kept as 10 and priced as 10^2), an
action inside the clip untouched, the deployment runner clipping the same way from the policy's
metadata, and a bad clip refused in one line."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.envs.mdp.rewards import action_rate_l2
from contactmimic.errors import ConfigError
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.runs.export import env_metadata
from contactmimic.tasks.humanoid.config import tracking_env_cfg
from deploy_env import deploy_env

CLIP = 10.0


def test_a_clipped_action_is_kept_and_priced_at_the_clip():
    env = deploy_env(action_clip=CLIP)
    try:
        assert env.cfg.actions.clip == CLIP
        actions = torch.from_numpy(np.random.default_rng(0).uniform(-0.5, 0.5, (1, env.num_actions))).float()
        actions[0, 20] = 100.0  # a wrist joint (range +-21.7 actions): the clip, not the range, binds
        env.reset()
        env.step(actions.clone())
        kept = env.actions[0]
        assert kept[20].item() == CLIP
        inside = torch.ones_like(kept, dtype=torch.bool)
        inside[20] = False
        torch.testing.assert_close(kept[inside], actions[0][inside])
        base = env.default_ctrl[env.actuator_ids].double()[20]
        assert env.targets[0, 20].item() == pytest.approx(float(base + env.action_scale[20] * CLIP))
        # previous actions are 0 after the reset: the term prices the kept actions' squares
        assert action_rate_l2(env).item() == pytest.approx(float((kept.double() ** 2).sum()), rel=1e-5)
        assert env.get_observations()["actor"].abs().max().item() < 100.0  # the last action observed is the clip
    finally:
        env.close()


def test_the_runner_clips_as_the_env_does():
    from contactmimic.deploy.sim2sim import Sim2Sim

    env = deploy_env(action_clip=CLIP)
    try:
        env.reset()
        actions = torch.zeros(1, env.num_actions)
        actions[0, 20] = -100.0
        env.step(actions.clone())
        meta = env_metadata(env, ["actor"]) | {"history_group": None}
        assert meta["action_clip"] == CLIP
        runner = Sim2Sim(meta, sitting_clip())
        runner.act(actions[0].numpy().astype(float))
        np.testing.assert_allclose(runner.last_action, env.actions[0].numpy(), atol=1e-6)
        np.testing.assert_allclose(runner.targets, env.targets[0].numpy(), atol=1e-9)
    finally:
        env.close()


def test_a_bad_clip_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="action_clip must be positive"):
        tracking_env_cfg(sitting_clip, action_clip=0.0)
