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

from contactmimic import quat
from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.errors import ConfigError
from contactmimic.sim import names as sensor_names
from contactmimic.tasks.articulated.demo import Grasp
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX

PINCH_LINKS = ("index", "thumb")


class ParallelJaw:
    name = "parallel_jaw"

    def __init__(self, env, grasp: Grasp, handle_site: str, lead: float = 0.03) -> None:
        self._lead = lead
        self._rel_pos, self._rel_rot = grasp.wrist_in_handle
        self._mount_pos, self._mount_rot = grasp.mount.pos, grasp.mount.rot
        site = OBJECT_PREFIX + handle_site
        self._pos = env.sensors.slice(sensor_names.framepos(site))
        self._quat = env.sensors.slice(sensor_names.framequat(site))
        fingers = np.array(grasp.ctrl, dtype=float)
        for i, joint in enumerate(hand_mod.JOINT_NAMES[6:], start=6):
            if not any(f"_{finger}" in joint for finger in PINCH_LINKS):
                fingers[i] = 0.0  # open the other fingers
        self._finger_targets = torch.as_tensor(fingers[6:])

    def wrist_targets(self, env) -> torch.Tensor:
        """(N, 6) wrist joint targets: the grasp pose at the measured handle, led along its outward axis."""
        data = env.sim.sensordata.numpy()
        pos, rot = data[:, self._pos], quat.to_matrix(data[:, self._quat])
        wrist_pos = pos + rot @ self._rel_pos + self._lead * rot[:, :, 0]
        wrist_rot = rot @ self._rel_rot
        out = np.empty((env.num_envs, 6))
        held = env.target_base()[:, :6].numpy()
        for i in range(env.num_envs):
            local_pos = self._mount_rot.T @ (wrist_pos[i] - self._mount_pos)
            local_rot = self._mount_rot.T @ wrist_rot[i]
            try:
                out[i] = hand_mod.wrist_qpos_from_pose(local_pos, local_rot)
            except ConfigError:  # the pose left the wrist's range: hold the current targets
                out[i] = held[i]
        return torch.as_tensor(out)

    def __call__(self, env, obs, stochastic: bool = False) -> torch.Tensor:
        target = torch.cat([self.wrist_targets(env), self._finger_targets.expand(env.num_envs, -1)], dim=1)
        return env.actions_toward(target)
