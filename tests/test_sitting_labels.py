"""The built-in sitting clip replayed kinematically: labels derived from its geometry agree with the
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
from contactmimic.motion.labels import contact_distances, derive_labels
from contactmimic.motion.library.sitting import chair_scene_spec, sitting_qpos


def test_derived_labels_agree_with_contact_sensors_on_a_sitting_clip():
    spec, contact = chair_scene_spec()
    model = spec.compile()
    frames = sitting_qpos(model)
    dist, _ = contact_distances(model, frames, contact.bodies, contact.parts)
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
    pelvis, seat = list(contact.bodies).index("pelvis"), list(contact.parts).index("seat")
    assert derived[-1, pelvis, seat] and simulated[-1, pelvis, seat]  # seated: the pelvis is on the seat
    assert not derived[0].any() and not simulated[0].any()  # standing: nothing touches the chair
    assert derived.any(axis=(1, 2)).sum() > 90  # about half the clip is seated
    assert agree >= 0.95, f"labels agree on {agree:.1%} of frames"
