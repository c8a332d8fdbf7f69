"""A sitting clip replayed kinematically: labels derived from its geometry agree with the
simulator's contact sensors on at least 95 % of frames.

In a kinematic replay the solver's forces are not those of a physical motion (the robot is posed,
not balanced: at the seated frame the seat gets 0 N while the floor gets 4x the robot's weight), so
the comparison uses the contact sensors' "found" field, MuJoCo's own contact detection.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from contactmimic.contact.sensor import ContactSensor
from contactmimic.contact.spec import ContactSpec, add_contact_sensors
from contactmimic.motion.labels import contact_distances, derive_labels
from contactmimic.sim.spec import scene_spec
from contactmimic.tasks.humanoid.contact_bodies import CONTACT_BODIES
from contactmimic.tasks.humanoid.g1 import add_g1, home_qpos
from contactmimic.tasks.humanoid.props import PropCfg, add_prop, part_geoms

SIT = {"hip_pitch": -1.55, "knee": 1.55, "ankle_pitch": 0.0, "shoulder_pitch": -0.9, "elbow": 0.6}
"""Seated: thighs level, shanks vertical, arms reaching forward (clear of the seat)."""
SIT_ROOT_Z = 0.462  # feet on the floor in the sitting pose
SEAT_TOP = 0.32  # the pelvis sphere sinks 8 mm and the hip capsules 2 mm into the seat: seated
START_X = 0.35  # standing in front of the chair (the seat spans x in [-0.2, 0.1])


def _scene():
    spec = scene_spec(timestep=0.005)
    add_g1(spec)
    chair = PropCfg("chair", width=0.5, depth=0.3, height=SEAT_TOP, backrest_height=0.4, thickness=0.03)
    add_prop(spec, chair, pos=(-0.05, 0.0, 0.0))
    contact = ContactSpec(bodies=dict(CONTACT_BODIES), parts=part_geoms(chair), distance_parts=("seat",))
    add_contact_sensors(spec, contact)
    return spec.compile(), contact


def _sitting_clip(model) -> np.ndarray:
    """(200, nq): 2 s from standing 0.35 m in front of the seat down onto it, then 2 s seated."""
    stand = home_qpos(model)
    stand[0] = START_X
    sit = stand.copy()
    sit[0], sit[2] = 0.0, SIT_ROOT_Z
    for side in ("left", "right"):
        for joint, value in SIT.items():
            sit[model.jnt_qposadr[model.joint(f"{side}_{joint}_joint").id]] = value
    s = np.clip(np.arange(200) / 99.0, 0.0, 1.0)[:, None]
    return stand + s * (sit - stand)


def test_derived_labels_agree_with_contact_sensors_on_a_sitting_clip():
    model, contact = _scene()
    frames = _sitting_clip(model)
    bodies, parts = dict(CONTACT_BODIES), contact.parts
    dist, _ = contact_distances(model, frames, bodies, parts)
    derived = derive_labels(dist)  # (T, 12, 3)
    sensor = ContactSensor(model, contact)
    data = mujoco.MjData(model)
    simulated = np.zeros_like(derived)
    for t, qpos in enumerate(frames):
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        simulated[t] = sensor.found(torch.from_numpy(data.sensordata.copy()).unsqueeze(0))[0].numpy()
    agree = (derived == simulated).reshape(len(frames), -1).all(axis=1).mean()
    pelvis, seat = list(bodies).index("pelvis"), list(parts).index("seat")
    assert derived[-1, pelvis, seat] and simulated[-1, pelvis, seat]  # seated: the pelvis is on the seat
    assert not derived[0].any() and not simulated[0].any()  # standing: nothing touches the chair
    assert agree >= 0.95, f"labels agree on {agree:.1%} of frames"
