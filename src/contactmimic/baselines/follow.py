"""The wrist of a scripted controller that follows the handle: the grasp's wrist pose relative to the
handle, placed at the handle's *measured* pose and led ``lead`` metres along the handle's outward
axis (+x of the handle frame, the way it moves as the part opens), turned into the six wrist joint
targets by the hand's closed-form inverse. Shared by the parallel-jaw pinch and the adaptive opener.
"""

from __future__ import annotations

import contextlib

import numpy as np
import torch

from contactmimic import quat
from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.errors import ConfigError
from contactmimic.sim import names as sensor_names
from contactmimic.tasks.articulated.demo import Grasp
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX


class HandleFollower:
    def __init__(self, env, grasp: Grasp, handle_site: str) -> None:
        self._rel_pos, self._rel_rot = grasp.wrist_in_handle
        self._mount_pos, self._mount_rot = grasp.mount.pos, grasp.mount.rot
        site = OBJECT_PREFIX + handle_site
        self.pos = env.sensors.slice(sensor_names.framepos(site))
        """Columns of the handle site's world position in the sensor data."""
        self._quat = env.sensors.slice(sensor_names.framequat(site))

    def wrist_targets(self, env, lead: float | np.ndarray) -> torch.Tensor:
        """(N, 6) wrist joint targets with the grasp at the measured handle led by ``lead`` (m, one or
        per world); a world whose pose leaves the wrist's range holds where it is."""
        data = env.sim.sensordata.numpy().astype(np.float64)
        pos, rot = data[:, self.pos], quat.to_matrix(data[:, self._quat])
        lead = np.broadcast_to(np.asarray(lead, dtype=np.float64), (env.num_envs,))
        wrist_pos = pos + rot @ self._rel_pos + lead[:, None] * rot[:, :, 0]
        wrist_rot = rot @ self._rel_rot
        out = env.target_base()[:, :6].numpy().copy()
        for i in range(env.num_envs):  # closed form per world: microseconds each
            with contextlib.suppress(ConfigError):
                out[i] = hand_mod.wrist_qpos_from_pose(
                    self._mount_rot.T @ (wrist_pos[i] - self._mount_pos), self._mount_rot.T @ wrist_rot[i]
                )
        return torch.as_tensor(out)
