"""A standing controller for the G1: the table's joint PD plus a centre-of-mass feedback on the ankles.

Why one is needed: joint PD at the table's gains cannot hold the G1 upright on its own. Tipping
about the ankles, gravity gives a moment of M g h per radian (33.3 kg, centre of mass 0.63 m above
the ankle axis: about 205 N m/rad), while the two ankle-pitch servos resist with 2 x 28.5 N m/rad.
The ankle mode is statically unstable, so from the home keyframe (centre of mass 3.4 cm ahead of the
ankle axis) the robot leans onto its toes and falls within about 2 s. A trained policy closes this
loop; for checks without one (does the rebuilt model stand? do the contacts, inertias and home pose
hold?) this module closes it the simplest way a servo-driven humanoid can: shift the ankle-pitch and
ankle-roll PD targets in proportion to the horizontal offset of the whole-body centre of mass from
the middle of the feet, and to its velocity (the "ankle strategy" of human balance).

``stability_margin`` gives the numbers of that argument from a compiled model, so a test can state
the fact rather than just observe the fall.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.assets.g1.robot import DECIMATION, ROOT_JOINT, home_ctrl
from contactmimic.errors import ConfigError

FEET = ("left_ankle_roll_link", "right_ankle_roll_link")


@dataclass(frozen=True)
class AnkleGains:
    """Target shift per metre of centre-of-mass offset (rad/m) and per m/s of its velocity.

    Chosen by a sweep from the home keyframe (10 s upright, offset settles to about 1 cm); the
    signs follow the joints' axes: a forward offset needs more ankle-pitch target, a leftward one
    less ankle-roll target.
    """

    pitch_per_m: float = 20.0
    pitch_per_m_s: float = 2.0
    roll_per_m: float = -10.0
    roll_per_m_s: float = 0.0


def stability_margin(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    """Gravity's tipping stiffness about the ankle axis (M g h, N m/rad) against the summed
    ankle-pitch PD stiffness, for the robot in ``data``'s pose (call ``mj_forward`` first)."""
    root = model.joint(ROOT_JOINT).id
    pelvis = model.jnt_bodyid[root]
    ankle = model.joint("left_ankle_pitch_joint").id
    height = float(data.subtree_com[pelvis][2] - data.xanchor[ankle][2])
    gravity = float(model.body_subtreemass[pelvis] * -model.opt.gravity[2] * height)
    servo = sum(
        float(model.actuator_gainprm[model.actuator(f"{side}_ankle_pitch_joint").id, 0]) for side in ("left", "right")
    )
    return {"gravity_stiffness": gravity, "ankle_stiffness": servo, "com_height_above_ankle": height}


class AnkleBalance:
    """PD targets that keep the G1 standing: the home pose, with the ankle targets shifted by the
    centre-of-mass feedback. Call ``ctrl(data)`` once per control period (``DECIMATION`` physics
    steps); it estimates the centre-of-mass velocity from consecutive calls."""

    def __init__(self, model: mujoco.MjModel, gains: AnkleGains = AnkleGains(), *, period: float | None = None) -> None:
        names = [model.actuator(i).name for i in range(model.nu)]
        try:
            self._pitch = [names.index(f"{s}_ankle_pitch_joint") for s in ("left", "right")]
            self._roll = [names.index(f"{s}_ankle_roll_joint") for s in ("left", "right")]
        except ValueError as err:
            raise ConfigError(f"AnkleBalance needs the G1's ankle actuators; the model has {names[:6]}...") from err
        self._pelvis = model.jnt_bodyid[model.joint(ROOT_JOINT).id]
        self._feet = [model.body(f).id for f in FEET]
        self._home = home_ctrl(model)
        self._range = model.actuator_ctrlrange.copy()
        self._gains = gains
        self._period = period if period is not None else DECIMATION * model.opt.timestep
        self._last_com: np.ndarray | None = None

    def offset(self, data: mujoco.MjData) -> np.ndarray:
        """(2,) horizontal offset of the centre of mass from the middle of the feet, world frame (m)."""
        return data.subtree_com[self._pelvis][:2] - data.xpos[self._feet, :2].mean(axis=0)

    def ctrl(self, data: mujoco.MjData) -> np.ndarray:
        """(nu,) PD targets for this control period."""
        com = data.subtree_com[self._pelvis][:2].copy()
        vel = np.zeros(2) if self._last_com is None else (com - self._last_com) / self._period
        self._last_com = com
        off, g = self.offset(data), self._gains
        target = self._home.copy()
        target[self._pitch] += g.pitch_per_m * off[0] + g.pitch_per_m_s * vel[0]
        target[self._roll] += g.roll_per_m * off[1] + g.roll_per_m_s * vel[1]
        return np.clip(target, self._range[:, 0], self._range[:, 1])
