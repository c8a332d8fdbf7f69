"""The env contract on the built-in press task: shapes, resets, time-outs, NaN worlds, determinism,
per-world parameters, and that rsl_rl's PPO runner accepts it."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from tensordict import TensorDict

from contactmimic.envs import ContactEnv, RewardTermCfg
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg
from contactmimic.sim import WorldParam

N = 6


@pytest.fixture
def env() -> ContactEnv:
    return ContactEnv(make_env_cfg("press", num_envs=N, num_threads=2, history_length=4))


def test_observation_groups_and_step_outputs(env):
    obs = env.get_observations()
    assert isinstance(obs, TensorDict)
    assert obs["actor"].shape == (N, 11) and obs["actor"].dtype == torch.float32
    assert obs["critic"].shape == (N, 13)
    assert obs["history"].shape == (N, 4, 2 + 2 + 2)
    obs, rewards, dones, extras = env.step(torch.zeros(N, env.num_actions))
    assert rewards.shape == (N,) and dones.shape == (N,) and extras["time_outs"].shape == (N,)
    assert torch.isfinite(rewards).all()
    assert env.contact.labels.shape == (N, 1, 2)


def test_history_shifts_oldest_first(env):
    first = env.get_observations()["history"].clone()
    obs, *_ = env.step(torch.ones(N, env.num_actions))
    history = obs["history"]
    assert torch.equal(history[:, :-1], first[:, 1:])
    assert torch.allclose(history[:, -1, 2:4], torch.ones(N, 2))  # last_action is the newest frame


def test_time_out_after_episode_length(env):
    steps = env.max_episode_length
    assert steps == round(4.0 / 0.02)
    for t in range(steps):
        _, _, dones, extras = env.step(torch.zeros(N, env.num_actions))
        if t < steps - 1:
            assert not extras["time_outs"].any()
    assert extras["time_outs"].all() and dones.all()
    assert "Episode_Reward/command_match" in extras["log"]
    assert (env.episode_length_buf == 0).all()


def test_nan_world_keeps_others_stepping_and_reports_reset(env):
    for _ in range(3):
        env.step(torch.zeros(N, env.num_actions))
    env.sim.qvel[3, 0] = float("nan")
    obs, rewards, dones, extras = env.step(torch.zeros(N, env.num_actions))
    assert dones.tolist() == [False, False, False, True, False, False]
    assert not extras["time_outs"][3]
    assert extras["log"]["Sim/diverged_resets"] == 1.0
    assert env.episode_length_buf.tolist() == [4, 4, 4, 0, 4, 4]
    assert all(torch.isfinite(v).all() for v in obs.values())
    assert rewards[3] == 0.0
    _, _, dones, extras = env.step(torch.zeros(N, env.num_actions))
    assert not dones.any() and extras["log"]["Sim/diverged_resets_total"] == 1.0


def test_same_seed_same_rollout_and_other_seed_differs():
    def rollout(seed: int) -> torch.Tensor:
        env = ContactEnv(make_env_cfg("press", num_envs=N, num_threads=2, seed=seed))
        gen = torch.Generator().manual_seed(0)
        frames = []
        for _ in range(20):
            obs, *_ = env.step(torch.rand(N, env.num_actions, generator=gen) * 2 - 1)
            frames.append(obs["critic"])
        return torch.stack(frames)

    assert torch.equal(rollout(3), rollout(3))
    assert not torch.equal(rollout(3), rollout(4))


def test_damping_event_gives_each_world_its_own_damping(env):
    damping = env.sim.get_param(WorldParam.JOINT_DAMPING)
    nominal = torch.as_tensor(env.model.dof_damping)
    ratio = damping / nominal
    assert ((ratio >= 0.5) & (ratio <= 2.0)).all()
    assert len(set(damping[:, 0].tolist())) == N


def test_bad_env_input_fails_clearly(env):
    with pytest.raises(ConfigError, match=r"actions must have shape \(6, 2\)"):
        env.step(torch.zeros(N, 3))
    with pytest.raises(ConfigError, match="NaN or infinite in worlds \\[1\\]"):
        bad = torch.zeros(N, 2)
        bad[1, 0] = float("nan")
        env.step(bad)
    cfg = make_env_cfg("press", num_envs=2, num_threads=1)
    rewards = dict(cfg.rewards) | {"oops": RewardTermCfg(lambda env, gain: env.actions.sum(1), {"gian": 1.0})}
    with pytest.raises(ConfigError, match=r"Term 'oops' .* unknown params \['gian'\]; it accepts \['gain'\]"):
        ContactEnv(dataclasses.replace(cfg, rewards=rewards))
    with pytest.raises(ConfigError, match=r"Unknown task id 'pres'\. Did you mean 'press'"):
        make_env_cfg("pres")


def test_rsl_rl_ppo_runs_on_the_env(tmp_path):
    from rsl_rl.runners import OnPolicyRunner

    env = ContactEnv(make_env_cfg("press", num_envs=8, num_threads=2))
    train_cfg = {
        "num_steps_per_env": 8,
        "save_interval": 100,
        "obs_groups": {"actor": ["actor"], "critic": ["critic"]},
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": [32, 32],
            "activation": "elu",
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0},
        },
        "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu"},
        "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2, "learning_rate": 1e-3},
    }
    runner = OnPolicyRunner(env, train_cfg, log_dir=str(tmp_path), device="cpu")
    runner.learn(num_learning_iterations=2)
    assert runner.current_learning_iteration == 1  # iterations 0 and 1 ran
    assert any(p.name.startswith("events.out.tfevents") for p in tmp_path.iterdir())
    assert (tmp_path / "model_1.pt").exists()


def test_scripted_press_makes_pad_contact_and_lifting_breaks_it():
    from contactmimic.tasks.press.scene import BLOCK_POS, PAD_TOP_Z, TIP_RADIUS, tip_inverse_kinematics

    env = ContactEnv(make_env_cfg("press", num_envs=2, num_threads=1))
    assert not env.contact.labels.any()  # home: hovering above the pad
    home = env.default_ctrl.float()
    pressed = torch.tensor(tip_inverse_kinematics(BLOCK_POS[0], PAD_TOP_Z + TIP_RADIUS - 0.02))
    actions = ((pressed - home) / env.cfg.actions.scale).expand(2, -1)
    for _ in range(50):
        env.step(actions)
    assert env.contact.labels[:, 0].tolist() == [[True, False]] * 2  # pad, never the base
    assert (env.contact.forces[:, 0, 0] > 1.0).all()
    for _ in range(50):
        env.step(torch.zeros(2, 2))
    assert not env.contact.labels.any()
    assert (env.contact.distances[:, 0, 0] > 0.01).all()


def test_a_ramped_reward_weight_grows_by_the_step_count_and_a_resume_continues_it():
    """By hand: weight 2 ramped over control steps (2, 4) gives 0, 0, 1/2, 1, 1 of the unramped
    term's reward at steps 1-5 (the count is taken after the step), and an env that loads the count
    from a checkpoint's env state continues the ramp where it was."""
    cfg = make_env_cfg("press", num_envs=2, num_threads=1)
    one = lambda env: torch.ones(env.num_envs)  # noqa: E731
    plain = ContactEnv(dataclasses.replace(cfg, rewards={"one": RewardTermCfg(one, weight=2.0)}))
    ramped_cfg = dataclasses.replace(cfg, rewards={"one": RewardTermCfg(one, weight=2.0, ramp=(2, 4))})
    ramped = ContactEnv(ramped_cfg)
    zeros = torch.zeros(2, plain.num_actions)
    shares = []
    for _ in range(5):
        full = plain.step(zeros)[1]
        shares.append((ramped.step(zeros)[1] / full).tolist())
    assert shares == [[0.0, 0.0], [0.0, 0.0], [0.5, 0.5], [1.0, 1.0], [1.0, 1.0]]
    resumed = ContactEnv(ramped_cfg)
    resumed.load_state_dict({"common_step_counter": 2})
    assert resumed.state_dict()["common_step_counter"] == 2
    assert (resumed.step(zeros)[1] / plain.step(zeros)[1]).tolist() == [0.5, 0.5]
    with pytest.raises(ConfigError, match=r"ramp must be \(start, end\) control steps with 0 <= start <= end"):
        RewardTermCfg(one, ramp=(4, 2))
