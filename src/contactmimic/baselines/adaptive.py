"""A scripted controller that adapts: the calibration's proof that the hardest damping can be won.

The damping calibration (``eval.calibration``) asks two things of the nominal load: the open-loop
demo replay must fail at x4 (the shift matters), and a controller that *reads the part and adapts*
must still succeed there (adapting can win). This is that controller. Closed loop on measured
quantities only (the handle's pose, the part joint's value, the hand-handle contact force), it

- keeps the wrist at the grasp's pose relative to the handle's *measured* pose, led ``lead``
  metres along the handle's outward axis (+x of the handle frame: the way it moves as the part
  opens), so the pull stays tangent to a door's arc however far the part lags;
- **pulls harder when the part stalls**: ``lead`` starts at ``lead_min`` and grows by ``lead_gain``
  per step while the part gained less than ``stall_speed`` of its demo opening per second over the
  last ``window`` steps, up to ``lead_max`` (with the relative action semantics a lead of 0.05 m
  is the slides' full effort), and relaxes back while it moves;
- **squeezes harder when it pulls harder**: the finger flex targets lie ``squeeze`` x 0.05 rad
  beyond the current angles, ``squeeze`` rising with the pull from ``squeeze_min`` to 1;
- **re-grips**: when the palm drifts more than ``regrip_distance`` from the handle (or no finger
  touches it), the lead drops to zero so the wrist returns to the grasp pose on the handle, and
  the fingers close at full effort.

The hand's inverse kinematics is the wrist chain's closed form (``smplx_hand.wrist_qpos_from_pose``).
"""

from __future__ import annotations

import numpy as np
import torch

from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.baselines.follow import HandleFollower
from contactmimic.errors import ConfigError
from contactmimic.sim import names as sensor_names
from contactmimic.tasks.articulated.demo import Grasp
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX


class AdaptiveOpener:
    name = "adaptive"

    def __init__(
        self,
        env,
        grasp: Grasp,
        handle_site: str,
        joint: str,
        opening: float,
        *,
        lead_min: float = 0.003,
        lead_max: float = 0.05,
        lead_gain: float = 0.0005,
        stall_speed: float = 0.25,
        window: int = 10,
        squeeze_min: float = 0.5,
        regrip_distance: float = 0.06,
    ) -> None:
        if not 0 < lead_min <= lead_max:
            raise ConfigError(f"AdaptiveOpener: need 0 < lead_min <= lead_max, got {lead_min}, {lead_max}.")
        self._follow = HandleFollower(env, grasp, handle_site)
        self._palm = env.sensors.slice(sensor_names.framepos(hand_mod.PALM_SITE))
        self._q = env.sensors.slice(sensor_names.jointpos(OBJECT_PREFIX + joint))
        self._handle = env.contact_sensor.spec.part_index("handle")
        self._flex = torch.tensor(["_flex" in j for j in hand_mod.JOINT_NAMES[6:]])
        self._grasp_fingers = torch.as_tensor(grasp.ctrl[6:])
        self._opening = opening
        self._lead_min, self._lead_max, self._lead_gain = lead_min, lead_max, lead_gain
        self._stall = stall_speed * opening * window * env.step_dt
        self._window, self._squeeze_min, self._regrip = window, squeeze_min, regrip_distance
        self._lead = np.full(env.num_envs, lead_min)
        self._history = np.zeros((window, env.num_envs))
        self._seen = np.zeros(env.num_envs, dtype=int)

    def __call__(self, env, obs, stochastic: bool = False) -> torch.Tensor:
        data = env.sim.sensordata.numpy().astype(np.float64)
        fresh = env.episode_length_buf.numpy() == 0
        self._lead[fresh], self._seen[fresh] = self._lead_min, 0
        q = data[:, self._q].reshape(env.num_envs)
        self._history = np.roll(self._history, -1, axis=0)
        self._history[-1] = q
        self._history[:, fresh] = q[fresh]
        self._seen += 1
        gained = self._history[-1] - self._history[0]
        stalled = (self._seen >= self._window) & (gained < self._stall)
        self._lead = np.where(stalled, self._lead + self._lead_gain, self._lead - 0.5 * self._lead_gain)
        self._lead = np.clip(self._lead, self._lead_min, self._lead_max)
        palm_gap = np.linalg.norm(data[:, self._follow.pos] - data[:, self._palm], axis=1)
        touching = env.contact.forces[:, 1:, self._handle].sum(dim=1).numpy() > 0.0  # fingers on the handle
        regrip = (palm_gap > self._regrip) | ~touching
        lead = np.where(regrip, 0.0, self._lead)
        squeeze = np.where(
            regrip,
            1.0,
            self._squeeze_min
            + (1 - self._squeeze_min) * (self._lead - self._lead_min) / max(self._lead_max - self._lead_min, 1e-9),
        )
        actions = env.actions_toward(
            torch.cat([self._follow.wrist_targets(env, lead), self._grasp_fingers.expand(env.num_envs, -1)], dim=1)
        )
        flex = actions[:, 6:][:, self._flex]
        closing = flex.sign().clamp(min=0)  # squeeze only the joints still short of the grasp's closing
        actions[:, 6:][:, self._flex] = torch.as_tensor(squeeze, dtype=torch.float32)[:, None] * closing
        return actions
