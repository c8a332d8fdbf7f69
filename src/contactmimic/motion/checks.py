"""Checks of an authored (or imported) clip against physics: do its labels match what MuJoCo's
contact detection sees, do planted feet stay put, does the robot pass through objects where it
should not touch them, does it keep its balance (``motion.balance``), how fast do its joints move
(an IK that jumps between solutions makes a reference no policy can follow).

The agreement check replays the clip kinematically (each frame posed, ``mj_forward``) and compares
the labels with the contact sensors' "found" field, MuJoCo's own contact detection: in a posed
replay the solver's forces are not those of a physical motion (the robot is not balanced), so
force-based contact would say nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from contactmimic.contact.sensor import ContactSensor
from contactmimic.motion.balance import BalanceCheck, check_balance
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.kinematics import posed_frames
from contactmimic.motion.labels import contact_geometry
from contactmimic.motion.scene import clip_props, clip_qpos, tracking_scene_spec

PLANTED_SPEED = 1e-4
"""A sole target moving less than this (m per frame) on the floor is a planted phase."""


@dataclass(frozen=True)
class ClipCheck:
    label_agreement: float
    """Fraction of frames where every (body, part) label equals the simulator's contact detection."""
    max_foot_slide: float
    """Largest horizontal drift (m) of a sole within one of its planted phases."""
    max_uncommanded_penetration: float
    """Deepest penetration (m, >= 0) of a robot body into a part it is not commanded to touch."""
    balance: BalanceCheck
    """Whether the CoM stays over the support (``motion.balance``)."""
    max_joint_speed: float
    """Fastest joint (rad/s) between two frames: an IK that jumps between solutions shows here."""

    def as_dict(self) -> dict:
        return {
            "label_agreement": self.label_agreement,
            "max_foot_slide_m": self.max_foot_slide,
            "max_uncommanded_penetration_m": self.max_uncommanded_penetration,
            **self.balance.as_dict(),
            "max_joint_speed_rad_s": self.max_joint_speed,
        }


def clip_scene(clip: MotionClip):
    """(model, contact spec, (T, nq) states) of the clip's own scene."""
    props = clip_props(clip)
    spec, contact = tracking_scene_spec(
        props, [(clip.object_pos_w[0, o], clip.object_quat_w[0, o]) for o in range(len(props))]
    )
    model = spec.compile()
    return model, contact, clip_qpos(model, clip, props)


def sensor_labels(clip: MotionClip) -> np.ndarray:
    """(T, B, P) what MuJoCo's contact detection finds, per frame of a kinematic replay."""
    model, contact, frames = clip_scene(clip)
    sensor = ContactSensor(model, contact)
    data = mujoco.MjData(model)
    found = np.zeros((len(frames), len(contact.bodies), len(contact.parts)), dtype=bool)
    for t, qpos in enumerate(frames):
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        found[t] = sensor.found(torch.from_numpy(data.sensordata.copy()).unsqueeze(0))[0].numpy()
    return found


def label_agreement(clip: MotionClip) -> float:
    simulated = sensor_labels(clip)
    return float((simulated == clip.contact_labels).reshape(clip.num_frames, -1).all(axis=1).mean())


def planted_phases(spec, side: str) -> list[tuple[int, int]]:
    """(first, last) frame ranges where ``spec``'s sole target for ``side`` rests on the floor."""
    track = next((tr for tr in spec.tracks if tr.site == f"{side}_sole"), None)
    if track is None:
        return []
    pos, _ = track.at(spec.times())
    still = np.r_[True, np.linalg.norm(np.diff(pos, axis=0), axis=1) < PLANTED_SPEED] & (np.abs(pos[:, 2]) < 1e-3)
    phases, start = [], None
    for i, s in enumerate(still):
        if s and start is None:
            start = i
        if (not s or i == len(still) - 1) and start is not None:
            end = i if s else i - 1
            if end > start:
                phases.append((start, end))
            start = None
    return phases


def sole_positions(clip: MotionClip, side: str) -> np.ndarray:
    """(T, 3) the sole site of ``side`` along the clip (by FK of the IK model)."""
    from contactmimic.motion.authoring import ik_model

    return np.stack([data.site(f"{side}_sole").xpos.copy() for _, data in posed_frames(ik_model([]), clip)])


def foot_slide(clip: MotionClip, spec) -> float:
    worst = 0.0
    for side in ("left", "right"):
        sole = sole_positions(clip, side)
        for a, b in planted_phases(spec, side):
            drift = np.linalg.norm(sole[a : b + 1, :2] - sole[a, :2], axis=1).max()
            worst = max(worst, float(drift))
    return worst


def uncommanded_penetration(clip: MotionClip, spec) -> float:
    """Deepest penetration into a part where ``spec`` commands no contact of that body with it."""
    model, contact, frames = clip_scene(clip)
    distances = contact_geometry(model, frames, contact.bodies, contact.parts).distances  # (T, B, P)
    bodies, parts = list(contact.bodies), list(contact.parts)
    commanded = np.zeros_like(distances, dtype=bool)
    for t, ti in enumerate(spec.times()):
        for body, part in spec.commanded(float(ti)):
            commanded[t, bodies.index(body), parts.index(part)] = True
    depth = np.where(commanded, 0.0, -distances)
    return float(max(0.0, depth.max()))


def max_joint_speed(clip: MotionClip) -> float:
    """The fastest any joint moves (rad/s) between two consecutive frames."""
    if clip.num_frames < 2:
        return 0.0
    return float(np.abs(np.diff(clip.joint_pos, axis=0)).max() * clip.fps)


def check_clip(clip: MotionClip, spec) -> ClipCheck:
    return ClipCheck(
        label_agreement=label_agreement(clip),
        max_foot_slide=foot_slide(clip, spec),
        max_uncommanded_penetration=uncommanded_penetration(clip, spec),
        balance=check_balance(clip),
        max_joint_speed=max_joint_speed(clip),
    )
