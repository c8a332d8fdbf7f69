"""Every registered task builds and steps on the CPU backend, and the registry's configs keep their
invariants: fresh copies, sim settings applied by the one route, observation groups that the
learners can rely on."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from contactmimic.envs.config import EnvCfg
from contactmimic.envs.mixed import MixedEnvCfg, make_env, with_sim
from contactmimic.errors import ConfigError
from contactmimic.registry import get_task, make_env_cfg, task_ids

TASKS = task_ids()
STEPS = 8


def _parts(cfg: EnvCfg | MixedEnvCfg) -> list[EnvCfg]:
    return [part for _, part in cfg.parts] if isinstance(cfg, MixedEnvCfg) else [cfg]


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_every_registered_task_builds_and_steps(task):
    cfg = make_env_cfg(task, num_envs=len(_parts(make_env_cfg(task))), num_threads=1, seed=5)
    env = make_env(cfg)
    obs = env.get_observations()
    generator = torch.Generator().manual_seed(0)
    for _ in range(STEPS):
        actions = 0.3 * torch.randn(env.num_envs, env.num_actions, generator=generator)
        obs, rewards, dones, extras = env.step(actions)
        assert rewards.shape == (env.num_envs,) and bool(torch.isfinite(rewards).all()), task
        assert dones.dtype == torch.bool and extras["time_outs"].shape == (env.num_envs,)
        for group, value in obs.items():
            assert value.shape[0] == env.num_envs and bool(torch.isfinite(value).all()), (task, group)
    assert {"actor", "critic"} <= set(obs.keys())
    env.close()


@pytest.mark.parametrize("task", [t for t in TASKS if not t.startswith("motion-")])
def test_registry_configs_keep_their_invariants(task):
    first, second = make_env_cfg(task), make_env_cfg(task)
    assert first is not second and _parts(first)[0] is not _parts(second)[0]  # a fresh copy per lookup
    with pytest.raises(dataclasses.FrozenInstanceError):
        _parts(first)[0].seed = 1
    settings = make_env_cfg(task, num_envs=2 * len(_parts(first)), num_threads=1, seed=7)
    for i, part in enumerate(_parts(settings)):
        assert part.sim.num_threads == 1 and part.sim.num_envs == 2
        assert part.seed == 7 + i  # a mixed task's parts draw from different seeds
        assert part.episode_length_s > 0
        critic, actor = part.observations["critic"].terms, part.observations["actor"].terms
        assert set(actor) <= set(critic), "the critic sees at least what the actor sees"
        assert all(torch.isfinite(torch.tensor(r.weight)) for r in part.rewards.values())
        assert any(t.time_out for t in part.terminations.values()), "every task can end by time"


def test_sim_settings_take_one_route():
    mixed = make_env_cfg("open-all", num_envs=9)
    assert [part.sim.num_envs for part in _parts(mixed)] == [2, 2, 1, 1, 1, 1, 1]  # re-split, the first larger
    assert with_sim(mixed, num_threads=None) == mixed  # None keeps the setting
    with pytest.raises(ConfigError, match="does not take the overrides"):
        make_env_cfg("press", objects=("drawer_wide",))
    with pytest.raises(ConfigError, match="Unknown sim setting"):
        with_sim(make_env_cfg("press"), num_world=3)
    assert "seed" in get_task("press").env_cfg.__code__.co_varnames
