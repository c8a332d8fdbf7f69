"""Parallel-jaw primitive: the hand reduced to a two-finger pinch that pulls the handle along the
part's opening direction, closed loop on the measured handle pose, same contact model.

Index and thumb keep their grasp targets (the pinch); the middle, ring and little fingers open.
Each step the wrist target is the grasp's wrist pose relative to the handle, at the handle's
*measured* pose, moved ``lead`` metres along the handle's outward axis (the direction it moves as
the part opens): a gripper that follows the handle and keeps pulling. The wrist pose is turned
into joint targets with the hand's closed-form inverse and reached within the action limit.
"""

from __future__ import annotations

import numpy as np
import torch

from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.baselines.follow import HandleFollower
from contactmimic.tasks.articulated.demo import Grasp

PINCH_LINKS = ("index", "thumb")


class ParallelJaw:
    name = "parallel_jaw"

    def __init__(self, env, grasp: Grasp, handle_site: str, lead: float = 0.03) -> None:
        self._lead = lead
        self._follow = HandleFollower(env, grasp, handle_site)
        fingers = np.array(grasp.ctrl, dtype=float)
        for i, joint in enumerate(hand_mod.JOINT_NAMES[6:], start=6):
            if not any(f"_{finger}" in joint for finger in PINCH_LINKS):
                fingers[i] = 0.0  # open the other fingers
        self._finger_targets = torch.as_tensor(fingers[6:])

    def wrist_targets(self, env) -> torch.Tensor:
        """(N, 6) wrist joint targets: the grasp pose at the measured handle, led along its outward axis."""
        return self._follow.wrist_targets(env, self._lead)

    def __call__(self, env, obs, stochastic: bool = False) -> torch.Tensor:
        target = torch.cat([self.wrist_targets(env), self._finger_targets.expand(env.num_envs, -1)], dim=1)
        return env.actions_toward(target)
