"""Adaptive start sampling: probabilities worked out by hand, failures concentrate the starts, and the
task's reset event feeds it the worlds that terminated."""

from __future__ import annotations

import pytest
import torch

from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.tasks.humanoid.sampling import AdaptiveCfg, AdaptiveSampler


def test_probabilities_by_hand():
    # 4 bins of 10 frames; alpha 0.5: one failure in bin 2 gives failures [0, 0, 0.5, 0]
    sampler = AdaptiveSampler(
        40, 10.0, 40, AdaptiveCfg(bin_s=1.0, alpha=0.5, uniform_ratio=0.4, kernel_size=1, kernel_lambda=0.5)
    )
    assert sampler.num_bins == 4
    sampler.record(torch.tensor([25]))
    torch.testing.assert_close(sampler.failures, torch.tensor([0.0, 0.0, 0.5, 0.0], dtype=torch.float64))
    # p = failures + 0.1 = [0.1, 0.1, 0.6, 0.1]; smoothed[i] = p[i] + 0.5 p[i+1] (last bin padded with itself)
    smoothed = torch.tensor([0.15, 0.4, 0.65, 0.15], dtype=torch.float64)
    torch.testing.assert_close(sampler.probabilities(), smoothed / smoothed.sum())
    # a step without failures decays the estimate by (1 - alpha)
    sampler.record(torch.zeros(0, dtype=torch.long))
    torch.testing.assert_close(sampler.failures, torch.tensor([0.0, 0.0, 0.25, 0.0], dtype=torch.float64))


def test_failures_concentrate_the_starts():
    sampler = AdaptiveSampler(200, 50.0, 190, AdaptiveCfg(alpha=0.05))
    gen = torch.Generator().manual_seed(0)
    uniform = sampler.sample(4000, gen)
    assert uniform.min() >= 0 and uniform.max() <= 189
    assert abs(float((sampler.bin_of(uniform) == 1).float().mean()) - 0.25) < 0.03  # 4 bins, uniform
    assert sampler.entropy() == pytest.approx(1.0)
    for _ in range(100):  # worlds keep failing around frame 60-80 (bin 1)
        sampler.record(torch.randint(55, 85, (8,), generator=gen))
    starts = sampler.bin_of(sampler.sample(4000, gen))
    # the failing bin and (through the kernel) the one before it take nearly all starts
    assert float((starts == 1).float().mean()) > 0.5 and float((starts <= 1).float().mean()) > 0.95
    assert sampler.entropy() < 0.6


def test_bad_settings_fail_clearly():
    with pytest.raises(ConfigError, match="alpha"):
        AdaptiveCfg(alpha=0.0)
    with pytest.raises(ConfigError, match="num_startable"):
        AdaptiveSampler(10, 50.0, 11)


def test_reset_event_records_terminated_worlds():
    from contactmimic.envs.env import ContactEnv
    from contactmimic.tasks.humanoid.commands import motion_command
    from contactmimic.tasks.humanoid.config import sit_env_cfg

    env = ContactEnv(with_sim(sit_env_cfg(randomize=False, augment=False), num_envs=4, num_threads=1))
    try:
        command = motion_command(env)
        sampler = command.sampler
        assert sampler is not None and float(sampler.failures.sum()) == 0.0
        command.set_time(torch.tensor([5, 60, 120, 170]))
        env.termination_manager.terminated = torch.tensor([False, True, False, True])
        command.reset(torch.arange(4))  # worlds 1 and 3 failed at frames 60 (bin 1) and 170 (bin 3)
        assert float(sampler.failures.sum()) == 0.0  # counted at the next step: one EMA update per step
        command.step(env.step_dt)
        expected = torch.zeros(sampler.num_bins, dtype=torch.float64)
        expected[[1, 3]] = sampler.cfg.alpha
        torch.testing.assert_close(sampler.failures, expected)
    finally:
        env.close()
