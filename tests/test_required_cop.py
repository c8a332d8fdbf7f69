"""The dynamic balance check and the anticipated CoM path: the required centre of pressure by hand
(a clip at rest: under the CoM; a clip accelerating sideways at a: z_com a / g behind it), the
anticipation's window and ramp by hand, and the step-foot clip whose per-frame balance asks for a
CoP far outside its stance sole at the lift while the planned one keeps it near the sole."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from contactmimic.assets.g1.robot import ROOT_JOINT, home_qpos, joint_order
from contactmimic.motion.anticipation import bell_smooth, steady
from contactmimic.motion.authoring import ik_model
from contactmimic.motion.balance import cop_margin, required_cop
from contactmimic.motion.kinematics import Robot, clip_from_joints

G = 9.81


def _home_clip(accel_y: float, frames: int = 41):
    """The G1 in its home pose, its root moving sideways with a constant acceleration (m/s^2)."""
    model = ik_model([])
    qpos = home_qpos(model)
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    t = np.arange(frames) / 50.0
    pos = np.tile(qpos[root : root + 3], (frames, 1))
    pos[:, 1] += 0.5 * accel_y * t**2
    joints = [qpos[model.jnt_qposadr[model.joint(j).id]] for j in joint_order()]
    clip = clip_from_joints(
        Robot.from_model(model, joint_order()),
        fps=50.0,
        root_pos=pos,
        root_quat=np.tile(qpos[root + 3 : root + 7], (frames, 1)),
        joint_pos=np.tile(joints, (frames, 1)),
        joint_names=joint_order(),
        source="test",
    )
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    com = data.subtree_com[int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])].copy()
    mass = float(model.body_subtreemass[int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])])
    return clip, com, mass


def test_at_rest_the_cop_is_under_the_com_and_the_floor_carries_the_weight():
    clip, com, mass = _home_clip(0.0)
    cop, fz = required_cop(clip)
    np.testing.assert_allclose(cop, np.tile(com[:2], (clip.num_frames, 1)), atol=1e-6)
    np.testing.assert_allclose(fz, mass * G, rtol=1e-6)
    assert np.nanmax(cop_margin(clip)) < -0.02  # under the CoM, well inside the two feet


def test_a_sideways_acceleration_moves_the_cop_z_a_over_g_the_other_way():
    """No rotation: the floor's force is m (a + g) through the CoM, so its line meets the floor
    z_com a / g behind the CoM's projection (the interior frames: the ends' differences are one-sided)."""
    clip, com, mass = _home_clip(2.0)
    cop, fz = required_cop(clip)
    t = np.arange(clip.num_frames)[2:-2]
    expected_y = com[1] + 0.5 * 2.0 * (t / 50.0) ** 2 - com[2] * 2.0 / G
    np.testing.assert_allclose(cop[t, 1], expected_y, atol=2e-4)
    np.testing.assert_allclose(cop[t, 0], com[0], atol=1e-4)
    np.testing.assert_allclose(fz[t], mass * G, rtol=1e-4)


def test_a_source_counts_only_when_held_over_the_whole_window():
    active = np.array([1, 1, 1, 1, 0, 0, 1, 1, 1, 1], dtype=bool)[:, None]
    assert steady(active, 2)[:, 0].tolist() == [1, 1, 0, 0, 0, 0, 0, 0, 1, 1]


def test_the_bell_turns_a_step_into_a_monotone_ramp_of_its_width():
    step = np.r_[np.zeros(20), np.ones(20)]
    ramp = bell_smooth(step, 10)
    assert ramp[:15].max() == 0.0 and ramp[25:].min() == pytest.approx(1.0)
    assert (np.diff(ramp) >= -1e-12).all() and 0.0 < ramp[20] < 1.0
    np.testing.assert_allclose(bell_smooth(np.full(30, 0.3), 10), 0.3)  # a constant stays


@pytest.mark.slow
def test_step_foot_on_chair_lifts_its_foot_with_its_weight_over_the_other_one():
    """The per-frame balance swings the robot over its stance foot in the frames the foot lifts
    (1.08-1.22 s): the motion then needs a CoP up to 0.7 m outside the sole. Planned 0.4 s ahead,
    the CoM is over the stance foot before the lift and the lift's frames need it within 5 cm."""
    from contactmimic.motion.library import library_clip

    lift = slice(54, 61)  # 1.08-1.20 s
    per_frame = cop_margin(library_clip("step_foot_on_chair"))
    planned = cop_margin(library_clip("step_foot_on_chair", balance_lead_s=0.4))
    assert np.nanmax(per_frame[lift]) > 0.15
    assert np.nanmax(planned[lift]) < 0.05


@pytest.mark.slow
def test_sit_and_squat_planned_with_a_margin_holds_its_squat_over_the_feet():
    """The registered clip holds its squat (4.0-6.0 s) with the CoM 1.9 cm inside the heels' edge, a
    posture the first push tips over; planned 0.4 s ahead at a 7 cm margin the squat keeps it at least
    6 cm inside the feet, and the seated window (its labels) is where it was, within a frame."""
    from contactmimic.motion.balance import com_margin
    from contactmimic.motion.library import library_clip

    squat = slice(205, 300)  # 4.1-6.0 s at 50 fps
    registered = library_clip("sit_and_squat")
    planned = library_clip("sit_and_squat", balance_lead_s=0.4, balance_margin=0.07)
    assert com_margin(registered, props=False)[squat].max() > -0.025
    assert com_margin(planned, props=False)[squat].max() < -0.06
    seated = [np.flatnonzero(c.contact_labels.any(axis=(1, 2))) for c in (registered, planned)]
    assert len(seated[0]) == len(seated[1]) and abs(seated[0][0] - seated[1][0]) <= 1


def test_a_plan_from_a_time_on_leaves_the_earlier_frames_free_and_the_later_ones_as_planned():
    """``from_s`` zeroes the planned move before it and the bell ramps it in over one lead: the path is
    free (NaN) until half a lead before ``from_s`` and the whole clip's plan from half a lead after it."""
    from contactmimic.motion.anticipation import anticipated_com_path
    from contactmimic.motion.authoring import _planning
    from contactmimic.motion.library import library_clip, motion_spec

    spec = motion_spec("sit_and_squat")  # balance=False: its registered clip is the unbalanced solve
    base = library_clip("sit_and_squat")
    whole = anticipated_com_path(spec, base, 0.4, **_planning(spec, 0.07))
    late = anticipated_com_path(spec, base, 0.4, **_planning(spec, 0.07, 4.4))
    assert np.isfinite(whole[200:211]).all()  # 4.0-4.2 s: the whole clip's plan moves the squat there
    assert np.isnan(late[:210]).all()  # before 4.2 s = 4.4 - half a lead
    np.testing.assert_allclose(late[231:], whole[231:], atol=1e-12, equal_nan=True)  # from 4.6 s on


def test_a_margin_needs_a_planned_balance_and_a_sole_to_plan_in():
    from contactmimic.errors import ConfigError
    from contactmimic.motion.authoring import MAX_COM_MARGIN, planned_solve
    from contactmimic.motion.library import library_clip, motion_spec

    with pytest.raises(ConfigError, match="balance_lead_s > 0"):
        library_clip.__wrapped__("sit_and_squat", balance_margin=0.07)
    with pytest.raises(ConfigError, match="com_margin must be in"):
        planned_solve(motion_spec("sit_and_squat"), 0.4, com_margin=MAX_COM_MARGIN)
    with pytest.raises(ConfigError, match="balance_from_s applies to a planned balance only"):
        library_clip.__wrapped__("sit_and_squat", balance_from_s=4.4)
    with pytest.raises(ConfigError, match=r"from_s must be in \[0, 8\) s"):
        planned_solve(motion_spec("sit_and_squat"), 0.4, from_s=8.0)
