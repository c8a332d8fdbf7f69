"""``ActionCfg.saturate``: the env keeps the action the control ranges let through. The dynamics
equal the raw action's (the targets are clipped either way), the kept action of a joint pushed far
past its range is that range's edge in action units (by hand), the action-rate term prices the kept
action, and the deployment runner's last-action observation keeps the same action as the env."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mdp.rewards import action_rate_l2
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.runs.export import env_metadata
from deploy_env import deploy_env

FAR = 100.0


def _env(saturate: bool) -> ContactEnv:
    return deploy_env(action_saturation=saturate)


def _actions(num_actions: int) -> torch.Tensor:
    actions = torch.from_numpy(np.random.default_rng(0).uniform(-0.5, 0.5, (1, num_actions))).float()
    actions[0, 0], actions[0, 3] = FAR, -FAR  # the first joint far past its upper edge, the fourth its lower
    return actions


def test_saturated_actions_move_the_robot_as_raw_ones_and_cost_their_range():
    raw, saturated = _env(False), _env(True)
    try:
        assert saturated.cfg.actions.saturate and not raw.cfg.actions.saturate
        actions = _actions(raw.num_actions)
        raw.reset(), saturated.reset()
        raw.step(actions.clone()), saturated.step(actions.clone())
        torch.testing.assert_close(saturated.targets, raw.targets)
        torch.testing.assert_close(saturated.sim.qpos, raw.sim.qpos)
        base = saturated.default_ctrl[saturated.actuator_ids].double()
        scale = saturated.action_scale
        high, low = saturated._ctrl_high.reshape(-1), saturated._ctrl_low.reshape(-1)
        kept = saturated.actions[0].double()
        assert kept[0].item() == pytest.approx(float((high[0] - base[0]) / scale[0]))
        assert kept[3].item() == pytest.approx(float((low[3] - base[3]) / scale[3]))
        assert abs(kept[0].item()) < 25 and abs(kept[3].item()) < 25  # G1's ranges: at most ~22 actions wide
        inside = torch.ones_like(kept, dtype=torch.bool)
        inside[[0, 3]] = False
        torch.testing.assert_close(kept[inside].float(), actions[0][inside])  # what the range lets through
        assert raw.actions[0, 0].item() == FAR  # the raw env keeps the raw action
        # the action-rate term (previous actions 0 after the reset) prices what each env kept
        assert action_rate_l2(saturated).item() == pytest.approx(float((kept**2).sum()), rel=1e-5)
        assert action_rate_l2(raw).item() > 2 * FAR**2 - 1
    finally:
        raw.close(), saturated.close()


def test_the_runner_keeps_the_action_the_env_kept():
    from contactmimic.deploy.sim2sim import Sim2Sim

    for saturate in (False, True):
        env = _env(saturate)
        env.reset()
        actions = _actions(env.num_actions)
        env.step(actions.clone())
        meta = env_metadata(env, ["actor"]) | {"history_group": None}
        assert meta["action_saturate"] is saturate
        runner = Sim2Sim(meta, sitting_clip())
        runner.act(actions[0].numpy().astype(float))
        np.testing.assert_allclose(runner.last_action, env.actions[0].numpy(), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(runner.targets, env.targets[0].numpy(), atol=1e-9)
        env.close()
