"""The standing lead-in (``motion.lead_in``): the first frame held, the clip unchanged after it."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.lead_in import held_clip, standing_clip, with_lead_in


def _clip() -> MotionClip:
    """Three frames of one joint, one body, one object and one contact pair, every array filled."""
    quat = np.array([[1.0, 0.0, 0.0, 0.0]] * 3)
    labels = np.array([False, True, True]).reshape(3, 1, 1)
    return MotionClip(
        fps=10.0,
        joint_names=("knee",),
        body_names=("pelvis",),
        root_pos=np.array([[0.0, 0.0, 0.8], [0.1, 0.0, 0.8], [0.2, 0.0, 0.8]]),
        root_quat=quat,
        joint_pos=np.array([[0.1], [0.2], [0.3]]),
        joint_vel=np.array([[0.0], [1.0], [1.0]]),
        body_pos_w=np.array([[[0.0, 0.0, 0.8]], [[0.1, 0.0, 0.8]], [[0.2, 0.0, 0.8]]]),
        body_quat_w=quat[:, None],
        body_lin_vel_w=np.array([[[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]]]),
        body_ang_vel_w=np.zeros((3, 1, 3)),
        object_names=("box",),
        object_pos_w=np.array([[[1.0, 0.0, 0.5]], [[1.0, 0.0, 0.6]], [[1.0, 0.0, 0.7]]]),
        object_quat_w=quat[:, None],
        contact_body_names=("pelvis",),
        part_names=("box",),
        contact_labels=labels,
        source="test",
    )


def test_the_first_frame_is_held_and_the_clip_runs_on_after_it():
    clip = _clip()
    held = with_lead_in(clip, 0.2)  # 2 frames at 10 fps
    assert held.num_frames == 5
    assert held.duration == pytest.approx(clip.duration + 0.2)
    np.testing.assert_array_equal(held.root_pos[:, 0], [0.0, 0.0, 0.0, 0.1, 0.2])
    np.testing.assert_array_equal(held.joint_pos[:, 0], [0.1, 0.1, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(held.object_pos_w[:, 0, 2], [0.5, 0.5, 0.5, 0.6, 0.7])
    np.testing.assert_array_equal(held.contact_labels[:, 0, 0], [False, False, False, True, True])
    np.testing.assert_array_equal(held.joint_vel[:, 0], [0.0, 0.0, 0.0, 1.0, 1.0])  # still while held
    np.testing.assert_array_equal(held.body_lin_vel_w[:, 0, 0], [0.0, 0.0, 0.0, 1.0, 1.0])
    for name in ("root_pos", "joint_pos", "body_pos_w", "body_quat_w", "object_quat_w", "contact_labels"):
        np.testing.assert_array_equal(getattr(held, name)[2:], getattr(clip, name))
    assert "held 0.2 s" in held.source


def test_the_hold_rounds_to_whole_frames_and_zero_is_the_clip_itself():
    clip = _clip()
    assert with_lead_in(clip, 0.0) is clip
    assert with_lead_in(clip, 0.04) is clip  # under half a frame
    assert with_lead_in(clip, 0.16).num_frames == 5
    assert held_clip(_clip, 0.3).num_frames == 6


def test_a_standing_clip_is_the_first_frame_alone_for_as_long_as_asked():
    clip = _clip()
    stand = standing_clip(clip, 0.5)  # 10 fps: the first frame and 5 more
    assert stand.num_frames == 6 and stand.duration == pytest.approx(0.5)
    np.testing.assert_array_equal(stand.root_pos, np.repeat(clip.root_pos[:1], 6, axis=0))
    np.testing.assert_array_equal(stand.object_pos_w[:, 0, 2], [0.5] * 6)
    assert not stand.contact_labels.any()  # frame 0's labels
    assert not stand.joint_vel.any() and not stand.body_lin_vel_w.any()
    with pytest.raises(ConfigError, match=r"a standing clip must last at least one frame.s time, got 0\.05 s"):
        standing_clip(clip, 0.05)


def test_a_negative_lead_in_is_refused_in_one_line():
    with pytest.raises(ConfigError, match=r"lead-in must be >= 0 s, got -1.0"):
        with_lead_in(_clip(), -1.0)


def test_a_lead_in_and_a_standing_clip_together_are_refused_in_one_line():
    from contactmimic.registry import make_env_cfg

    with pytest.raises(ConfigError, match="lead_in_s and stand_s: give one"):
        make_env_cfg("motion-lean_on_backrest_1", num_envs=1, lead_in_s=1.0, stand_s=8.0)


def test_the_task_override_holds_both_the_clip_and_its_inflated_pair():
    """``--set lead_in_s=1.5`` on a library motion: the tracked clip and its paired variant, 75
    frames longer each, the same frame count (the augmentation swaps them frame by frame)."""
    from contactmimic.motion.library import library_clip
    from contactmimic.registry import make_env_cfg
    from contactmimic.tasks.humanoid.config import MOTION

    params = make_env_cfg("motion-lean_on_backrest_1", num_envs=1, lead_in_s=1.5).commands[MOTION].params
    clip, paired = library_clip("lean_on_backrest_1"), library_clip("lean_on_backrest_1", inflated=True)
    held, held_pair = params["clip"](), params["paired"]()
    assert held.num_frames == clip.num_frames + 75 == paired.num_frames + 75 == held_pair.num_frames
    np.testing.assert_array_equal(held.joint_pos[75:], clip.joint_pos)
    np.testing.assert_array_equal(held_pair.body_pos_w[75:], paired.body_pos_w)
    stand = make_env_cfg("motion-lean_on_backrest_1", num_envs=1, stand_s=8.0).commands[MOTION].params
    assert stand["clip"]().num_frames == stand["paired"]().num_frames == 401
    np.testing.assert_array_equal(stand["clip"]().joint_pos[-1], clip.joint_pos[0])


def test_an_evaluation_can_hold_a_shipped_policy_s_clip_longer_than_it_was_trained():
    """``eval-contact --lead-in-s``: the protocol's env for a policy trained without a lead-in, its
    clip 50 frames longer and still for the first 1.0 s; the results record the lead-in."""
    from contactmimic.eval.contact_eval import condition_env, motion_command
    from contactmimic.motion.library import library_clip
    from contactmimic.policies import SHIPPED_DIR

    policy = SHIPPED_DIR / "lean_on_backrest_1.onnx"
    _, env, _ = condition_env(policy, "original-on", episodes=1, num_threads=1, lead_in_s=1.0)
    state = motion_command(env).state
    assert state.num_frames == library_clip("lean_on_backrest_1").num_frames + 50
    np.testing.assert_array_equal(state.joint_pos[0].numpy(), state.joint_pos[49].numpy())
    env.close()
