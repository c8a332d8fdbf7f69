"""Trajectory tracking: replay the pure-geometry demo through the same PD controllers, open loop.

Each step the action moves the PD targets toward the demo's frame for the world's episode step, as
far as the action limit allows (0.05 rad or m from the current joint positions); nothing about the
part is measured, so a heavier damping
or a slipping grip goes uncorrected: the baseline the study contrasts with closed-loop policies.
"""

from __future__ import annotations

import torch

from contactmimic.tasks.articulated.demo import DemoTrajectory


class TrajectoryTracking:
    name = "tracking"

    def __init__(self, env, demo: DemoTrajectory) -> None:
        if abs(demo.dt - env.step_dt) > 1e-9:
            raise ValueError(f"demo dt {demo.dt} differs from the env's control period {env.step_dt}.")
        self._frames = torch.as_tensor(demo.hand_qpos, dtype=torch.float64)  # (T, 51)

    def __call__(self, env, obs, stochastic: bool = False) -> torch.Tensor:
        step = env.episode_length_buf.clamp(max=len(self._frames) - 1)
        target = self._frames[step]  # (N, 51): the frame this step should reach
        return env.actions_toward(target)
