"""CONTACTMimic metrics on hand-built trajectories, with the numbers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.errors import ConfigError
from contactmimic.eval.humanoid import (
    axis_yaw_offset,
    contact_bodies_made,
    contact_impulse,
    contact_precision_recall_f1,
    joint_jerk,
    key_joint_names,
    mean_key_joint_torque,
    mpjpe,
    object_displacement,
    object_lift,
    root_relative_error_by_body,
    termination_rate,
    yaw_aligned_root_error,
    yaw_alignment,
)


def _maps():
    # 4 steps, 2 bodies, 2 parts
    commanded = np.zeros((4, 2, 2), dtype=bool)
    commanded[1:, 0, 0] = True  # body 0 on part 0 from step 1
    commanded[:, 1, 1] = True  # body 1 on part 1 all along
    measured = np.zeros_like(commanded)
    measured[2:, 0, 0] = True  # made at steps 2, 3 (late by one)
    measured[0, 1, 0] = True  # body 1 touches the wrong part once
    return commanded, measured


def test_contact_counts_and_precision_recall_by_hand():
    commanded, measured = _maps()
    assert contact_bodies_made(commanded, measured) == 1  # body 0's pair; body 1 never made its pair
    prf = contact_precision_recall_f1(commanded, measured)
    # body 0: tp 2, made 2, commanded 3 -> precision 1, recall 2/3, F1 0.8
    assert prf["precision"][0] == pytest.approx(1.0) and prf["recall"][0] == pytest.approx(2 / 3)
    assert prf["f1"][0] == pytest.approx(0.8)
    # body 1: tp 0, made 1, commanded 4 -> precision 0, recall 0, F1 undefined
    assert prf["precision"][1] == 0.0 and prf["recall"][1] == 0.0 and np.isnan(prf["f1"][1])
    none = contact_precision_recall_f1(np.zeros((3, 1, 1), bool), np.zeros((3, 1, 1), bool))
    assert np.isnan(none["precision"][0]) and np.isnan(none["recall"][0])
    with pytest.raises(ConfigError, match="shapes"):
        contact_bodies_made(commanded, measured[:2])


def test_impulse_torque_and_displacement_by_hand():
    forces = np.zeros((4, 2, 2))
    forces[:, 0, 0] = 50.0  # 50 N for 4 steps of 0.02 s: 4 N s
    forces[1, 1, 1] = 10.0
    np.testing.assert_allclose(contact_impulse(forces, 0.02), [4.0, 0.2])
    names = ["left_hip_pitch_joint", "left_knee_joint", "waist_yaw_joint", "left_elbow_joint", "left_wrist_roll_joint"]
    assert key_joint_names(names) == ["left_hip_pitch_joint", "left_knee_joint", "left_elbow_joint"]
    torques = np.array([[10.0, -20.0, 100.0, 30.0, 100.0], [-10.0, 20.0, 100.0, -30.0, 100.0]])
    assert mean_key_joint_torque(torques, names) == pytest.approx(20.0)  # mean of |10|, |20|, |30|
    pos = np.zeros((5, 2, 3))
    pos[-1, 0] = [3.0, 4.0, 0.0]
    np.testing.assert_allclose(object_displacement(pos), [5.0, 0.0])
    pos[2, 1, 2] = 0.18  # the second object lifted 18 cm and put back: no displacement, a lift
    pos[3, 0, 2] = -0.05  # the first pushed down a little: it never rose
    np.testing.assert_allclose(object_displacement(pos), [5.0, 0.0])
    np.testing.assert_allclose(object_lift(pos), [0.0, 0.18])


def test_mpjpe_global_and_root_relative_by_hand():
    ref = np.zeros((2, 3, 3))
    ref[:, 1] = [0.0, 0.0, 1.0]
    ref[:, 2] = [1.0, 0.0, 0.0]
    shifted = ref + np.array([0.1, 0.0, 0.0])  # the whole body 10 cm off: global 100 mm, relative 0
    assert mpjpe(shifted, ref) == pytest.approx((100.0, 0.0))
    bent = ref.copy()
    bent[:, 2] = [1.0, 0.03, 0.0]  # one of three bodies 3 cm off: 10 mm both ways
    assert mpjpe(bent, ref) == pytest.approx((10.0, 10.0))


def test_per_body_and_yaw_aligned_errors_by_hand():
    """A body turned 10 degrees about the pelvis: its root-relative error is the chord of the turn at
    each body's radius, and the yaw alignment finds the 10 degrees and leaves no error; a bent
    posture keeps its error after the alignment."""
    ref = np.zeros((3, 3, 3))
    ref[:, 1] = [0.5, 0.0, 0.2]  # 0.5 m ahead of the pelvis
    ref[:, 2] = [0.0, 0.3, -0.4]  # 0.3 m to the side
    angle = np.deg2rad(10.0)
    turn = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    turned = ref @ turn.T + np.array([1.0, 2.0, 0.0])  # turned about the pelvis, then moved: global error only
    chord = 2 * np.sin(angle / 2)
    assert root_relative_error_by_body(turned, ref) == pytest.approx([0.0, 0.5 * chord, 0.3 * chord])
    assert mpjpe(turned, ref)[1] == pytest.approx(1000 * (0.5 + 0.3) * chord / 3)  # 29 mm of heading alone
    assert yaw_alignment(turned, ref) == pytest.approx(np.full(3, -angle))
    assert yaw_aligned_root_error(turned, ref) == pytest.approx(0.0, abs=1e-9)
    bent = ref.copy()
    bent[:, 2, 2] += 0.03  # 3 cm higher: no turn maps it back
    assert yaw_aligned_root_error(bent, ref) == pytest.approx(10.0)
    # the axis from body 1 to body 2, turned by 10 degrees with the rest: +10 degrees (counter-clockwise)
    assert axis_yaw_offset(turned, ref, 1, 2) == pytest.approx(np.full(3, angle))
    assert axis_yaw_offset(bent, ref, 1, 2) == pytest.approx(np.zeros(3), abs=1e-12)  # a height change turns nothing


def test_termination_and_jerk_by_hand():
    assert termination_rate([True, False, False, False]) == 0.25
    t = np.arange(10)[:, None] * 0.1
    assert joint_jerk(2.0 * t**3, 0.1) == pytest.approx(12.0)  # d3/dt3 of 2 t^3
    assert joint_jerk(5.0 * t**2, 0.1) == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ConfigError):
        termination_rate([])
