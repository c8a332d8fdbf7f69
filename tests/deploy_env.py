"""The deployable tracking env the deployment tests compare the runner against: the built-in sitting
clip, one world, one thread, nothing random (no randomization, augmentation or observation noise, a
clean command), the actor on encoders and the IMU; ``overrides`` are the task's options under test."""

from __future__ import annotations

from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.tasks.humanoid.config import tracking_env_cfg


def deploy_env(**overrides) -> ContactEnv:
    cfg = tracking_env_cfg(
        sitting_clip,
        randomize=False,
        augment=False,
        state_estimation=False,
        command_noise=0.0,
        observation_noise=False,
        **overrides,
    )
    return ContactEnv(with_sim(cfg, num_envs=1, num_threads=1))
