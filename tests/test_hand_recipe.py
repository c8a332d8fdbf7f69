"""The DragMesh-2 PPO recipe: a learning rate off rsl_rl's floor, the shared actor-critic trunk,
a mean action that starts near 0, the best-checkpoint rule and EMA actions at play."""

from __future__ import annotations

import contextlib
import io
import statistics
from types import SimpleNamespace

import pytest
import torch

from contactmimic.rl.recipes import hand_recipe


def _build(cfg, num_envs=16, log_dir=None):
    from contactmimic.runs.train import build

    with contextlib.redirect_stdout(io.StringIO()):
        return build("open-drawer_wide", cfg, num_envs=num_envs, num_threads=1, log_dir=log_dir)


def test_learning_rate_stays_off_the_floor(tmp_path):
    """Four updates of the recipe (one full-batch minibatch x 5 epochs, adaptive KL 0.01) on the hand
    task: the rate stays well above rsl_rl's 1e-5 floor (4 minibatches pinned it there, issue 19)."""
    from dataclasses import replace

    env, runner = _build(replace(hand_recipe(), method="pica", num_steps_per_env=16), log_dir=tmp_path)
    rates = []
    for _ in range(4):
        with contextlib.redirect_stdout(io.StringIO()):
            runner.learn(1)
        runner.current_learning_iteration += 1
        rates.append(runner.alg.learning_rate)
    env.close()
    assert statistics.median(rates) >= 1e-4, rates


def test_shared_trunk_and_small_initial_actions():
    from dataclasses import replace

    env, runner = _build(replace(hand_recipe(), method="pica", num_steps_per_env=4), num_envs=4)
    alg = runner.alg
    actor, critic = alg.actor, alg.critic
    assert critic.shares_history_encoder and "history_encoder" not in dict(critic.named_children())
    params = [p for g in alg.optimizer.param_groups for p in g["params"]]
    assert len(params) == len({id(p) for p in params})  # the shared encoder enters the optimizer once
    obs = env.get_observations()
    critic(obs).square().sum().backward()  # a value loss alone reaches the actor's history encoder
    grads = [p.grad for p in actor.history_encoder.parameters()]
    assert any(g is not None and g.abs().sum() > 0 for g in grads)
    with torch.no_grad():
        mean = actor(obs, stochastic_output=False)
    assert mean.abs().max() < 0.1, mean.abs().max()  # the head's last layer starts at 0.01 x
    env.close()
    env, runner = _build(replace(hand_recipe(), method="state_only", num_steps_per_env=4), num_envs=4)
    assert not runner.alg.critic.shares_history_encoder  # no history, nothing to share
    env.close()


def test_best_checkpoint_is_the_highest_training_return(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    from contactmimic.rl.runner import best_checkpoint, latest_checkpoint

    returns = [float(i) for i in range(30)] + [40.0 - i for i in range(30)]  # peaks at iteration 30
    with SummaryWriter(str(tmp_path)) as writer:
        for it, value in enumerate(returns):
            writer.add_scalar("Train/mean_reward", value, it)
    for it in (10, 20, 30, 40, 59):
        (tmp_path / f"model_{it}.pt").write_bytes(b"")
    # the 5-iteration means up to the saved ones: 8, 18, 30 (26..29 and 40), 32 (34..30), 13: not the
    # single best iteration (30) but the best smoothed return
    assert best_checkpoint(tmp_path).name == "model_40.pt"
    assert latest_checkpoint(tmp_path).name == "model_59.pt"


def test_ema_actions_by_hand():
    from contactmimic.eval.articulated import EmaPolicy

    env = SimpleNamespace(episode_length_buf=torch.tensor([0, 0]))
    outputs = iter([torch.tensor([[1.0], [0.0]]), torch.tensor([[0.0], [1.0]]), torch.tensor([[1.0], [1.0]])])
    policy = EmaPolicy(lambda env, obs, stochastic: next(outputs), alpha=0.25)
    assert policy(env, None).flatten().tolist() == [1.0, 0.0]  # a new episode starts from the policy's action
    env.episode_length_buf = torch.tensor([1, 1])
    assert policy(env, None).flatten().tolist() == [0.75, 0.25]
    env.episode_length_buf = torch.tensor([2, 0])  # world 1 started a new episode
    assert policy(env, None).flatten().tolist() == pytest.approx([0.8125, 1.0])
    with pytest.raises(Exception, match="alpha"):
        EmaPolicy(lambda *a: None, alpha=0.0)
