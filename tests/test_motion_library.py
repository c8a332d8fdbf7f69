"""The motion library: all ten motions authored with IK, checked against MuJoCo's contact detection
(kinematic replay), planted feet and penetration; their inflated-geometry variants stay close in
keypoints while nothing touches; keyframe interpolation and bad specs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from contactmimic.assets.props import PropCfg
from contactmimic.errors import ConfigError
from contactmimic.motion.authoring import MAX_JOINT_SPEED
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.keyframes import ContactWindow, Key, MotionSpec, PlacedProp, Track
from contactmimic.motion.library import MOTIONS, author_library, motion_spec
from contactmimic.tasks.humanoid.commands import motion_command


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    out = tmp_path_factory.mktemp("motions")
    return out, author_library(list(MOTIONS), out)


@pytest.mark.slow
def test_all_ten_motions_agree_with_the_simulator_and_keep_feet_planted(library):
    out, report = library
    assert sorted(report) == sorted(MOTIONS) and len(report) == 10
    for name, entry in report.items():
        clip = MotionClip.load(out / f"{name}.npz")
        assert 4.0 <= clip.duration <= 10.0 and clip.fps == 50.0, name
        assert clip.contact_labels.any(), f"{name}: no contact at all"
        assert entry["label_agreement"] >= 0.95, (name, entry)
        assert entry["max_foot_slide_m"] < 0.02, (name, entry)
        assert entry["max_uncommanded_penetration_m"] <= 0.01, (name, entry)
        assert entry["max_joint_speed_rad_s"] <= MAX_JOINT_SPEED + 1e-6, (name, entry)  # no IK jumps


@pytest.mark.slow
def test_inflated_variants_stay_close_without_contact(library):
    out, report = library
    for name, entry in report.items():
        original = MotionClip.load(out / f"{name}.npz")
        variant = MotionClip.load(out / f"{name}_inflated.npz")
        assert variant.num_frames == original.num_frames and variant.part_names == original.part_names
        dist = np.linalg.norm(variant.body_pos_w - original.body_pos_w, axis=-1).mean()
        assert dist < 0.05, (name, dist)
        assert entry["inflated"]["frames_without_contact"] >= 0.95, (name, entry)
        assert not variant.contact_labels[original.contact_labels].any(), name  # the commanded contacts are off
        assert entry["inflated"]["max_joint_speed_rad_s"] <= MAX_JOINT_SPEED + 1e-6, (name, entry)
    # the feet alone: the standing motions' variants stand, the seated ones' lean on the seat they avoid
    # (docs/results/seated_off/: the posture "off" asks for cannot be held there)
    outside = {name: entry["inflated"]["com_outside_feet_frames"] for name, entry in report.items()}
    standing = ("wipe_whiteboard", "lean_against_table", "kick_chair", "pick_up_box")
    assert all(outside[m] == 0.0 for m in standing), outside
    assert all(outside[m] > 0.2 for m in ("sit_and_squat", "lean_on_backrest_1", "sit_in_front_of_table")), outside


def test_an_inflated_variant_on_its_feet_is_solved_balanced_without_the_original_com(monkeypatch):
    """``on_feet=True`` solves the variant with the balance IK (no prop in its support: no contact is
    commanded) and without the original's CoM path, which would pull it back over the seat; the
    default keeps a seated spec unbalanced. The IK itself is replaced: what is checked is the wiring."""
    from contactmimic.motion import authoring

    calls = []

    def fake_solve(spec, **kwargs):
        calls.append((spec, kwargs))
        raise RuntimeError("solved")

    monkeypatch.setattr(authoring, "solve_ik", fake_solve)
    seated = motion_spec("sit_and_squat")
    assert not seated.balance
    for on_feet in (False, True):
        with pytest.raises(RuntimeError, match="solved"):
            authoring.author_inflated(seated, on_feet=on_feet)
    (default, default_kw), (feet, feet_kw) = calls
    assert not default.balance and feet.balance and not feet.contacts and not default.contacts
    assert default_kw["com_path"] is None and feet_kw["com_path"] is None
    assert feet_kw["inflate"] == default_kw["inflate"] == authoring.INFLATE_MARGIN
    with pytest.raises(ConfigError, match="inflated=True"):
        from contactmimic.motion.library import library_clip

        library_clip("sit_and_squat", on_feet=True)


def test_the_ik_keeps_joints_under_the_speed_bound_when_a_target_jumps():
    """A hand target that jumps 40 cm in one frame: unbounded, the IK follows it within the frame
    (tens of rad/s); bounded, no hinge moves faster than MAX_JOINT_SPEED between frames."""
    from contactmimic.motion.authoring import solve_ik

    hand = Track(
        "right_hand_tip",
        (
            Key(0.0, (0.25, -0.25, 0.9)),
            Key(0.5, (0.25, -0.25, 0.9), ease=False),
            Key(0.52, (0.25, -0.25, 1.3), ease=False),
        ),
        position_cost=2.0,
    )
    spec = MotionSpec("jump", "", 1.0, (), (Track("pelvis", (Key(0.0, (0.0, 0.0, 0.76)),)), hand))
    free, bounded = (solve_ik(spec, iterations=6, max_joint_speed=v) for v in (None, MAX_JOINT_SPEED))

    def peak(result) -> float:  # the fastest hinge (everything after the free joint's 7 qpos), rad/s
        return float(np.abs(np.diff(result.qpos[:, 7:], axis=0)).max() * 50.0)

    assert peak(free) > 2 * MAX_JOINT_SPEED
    assert peak(bounded) <= MAX_JOINT_SPEED + 1e-6
    assert bounded.site_error["right_hand_tip"][-1] < 0.02  # it still gets there, later


def test_the_library_motions_touch_what_their_names_say():
    """Each spec commands the contacts the study's motion has (no solving needed)."""
    expect = {
        "wipe_whiteboard": {("right_wrist", "board")},
        "sit_in_front_of_table": {("pelvis", "chair/seat"), ("left_wrist", "table/top"), ("right_wrist", "table/top")},
        "lean_on_backrest_1": {("pelvis", "seat"), ("torso", "backrest")},
        "lean_on_backrest_2": {("torso", "backrest"), ("left_shoulder", "backrest"), ("right_shoulder", "backrest")},
        "step_foot_on_chair": {("right_ankle", "seat")},
        "sit_on_table": {("pelvis", "top")},
        "lean_against_table": {("pelvis", "top")},
        "sit_and_squat": {("pelvis", "seat")},
        "kick_chair": {("right_ankle", "legs")},
        "pick_up_box": {("left_wrist", "box/box"), ("right_wrist", "box/box")},
    }
    for name, pairs in expect.items():
        spec = motion_spec(name)
        commanded = {(w.body, w.part) for w in spec.contacts}
        assert pairs <= commanded, (name, commanded)
        assert 4.0 <= spec.duration <= 10.0
    free = {name for name in MOTIONS if any(p.cfg.free for p in motion_spec(name).props)}
    assert free == {"kick_chair", "pick_up_box"}
    with pytest.raises(ConfigError, match="wipe_whiteboard"):
        motion_spec("wipe_board")


def test_min_jerk_and_linear_keys_by_hand():
    keys = (Key(0.0, (0.0, 0.0, 0.0)), Key(1.0, (1.0, 0.0, 0.0)), Key(2.0, (2.0, 0.0, 0.0), ease=False))
    track = Track("pelvis", keys)
    pos, quat = track.at(np.array([0.0, 0.25, 0.5, 1.0, 1.25, 3.0]))
    s = 0.25
    assert pos[1, 0] == pytest.approx(10 * s**3 - 15 * s**4 + 6 * s**5)  # 0.10352
    assert pos[2, 0] == pytest.approx(0.5) and pos[3, 0] == pytest.approx(1.0)
    assert pos[4, 0] == pytest.approx(1.25)  # the linear segment
    assert pos[5, 0] == pytest.approx(2.0) and quat is None  # held after the last key
    started = Track("left_hand", (Key(1.0, (0.5, 0.0, 1.0)), Key(2.0, None)), start=0.5)
    resolved = started.resolved(np.array([0.1, 0.2, 0.3]))
    p, _ = resolved.at(np.array([0.5, 2.0]))
    np.testing.assert_allclose(p, [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3]])  # begins and ends where the site was


def test_bad_specs_fail_clearly():
    chair = PlacedProp(PropCfg("chair"), (Key(0.0, (0.0, 0.0, 0.0)),))
    pelvis = Track("pelvis", (Key(0.0, (0.0, 0.0, 0.7)),))
    with pytest.raises(ConfigError, match="seat"):
        MotionSpec("x", "", 2.0, (chair,), (pelvis,), contacts=(ContactWindow("pelvis", "sofa", 0.0, 1.0),))
    with pytest.raises(ConfigError, match="left_wrist"):
        ContactWindow("left_hand", "seat", 0.0, 1.0)
    with pytest.raises(ConfigError, match="increase"):
        Track("pelvis", (Key(1.0, (0, 0, 0)), Key(0.5, (0, 0, 0))))
    with pytest.raises(ConfigError, match="start"):
        Track("pelvis", (Key(1.0, None),))
    from contactmimic.motion.authoring import solve_ik

    with pytest.raises(ConfigError, match="left_hand_tip"):
        solve_ik(MotionSpec("x", "", 0.1, (chair,), (Track("nose", (Key(0.0, (0, 0, 1.0)),)),)))


def test_cli_author_needs_one_name_or_all(tmp_path, capsys):
    from contactmimic.cli import main

    assert main(["motion", "author", "--out", str(tmp_path)]) == 2
    assert "--all" in capsys.readouterr().err
    assert main(["motion", "author", "kick_chairs", "--out", str(tmp_path)]) == 2
    assert "kick_chair" in capsys.readouterr().err


def test_cli_author_writes_a_clip_and_its_variant(tmp_path, capsys):
    from contactmimic.cli import main

    assert main(["motion", "author", "kick_chair", "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kick_chair"]["label_agreement"] >= 0.95
    assert (tmp_path / "kick_chair.npz").is_file() and (tmp_path / "kick_chair_inflated.npz").is_file()
    clip = MotionClip.load(tmp_path / "kick_chair.npz")
    chair = clip.object_names.index("chair")
    assert clip.object_pos_w[-1, chair, 0] - clip.object_pos_w[0, chair, 0] == pytest.approx(0.12)  # kicked away


def test_library_motion_task_pairs_its_inflated_variant():
    import torch

    from contactmimic.envs.env import ContactEnv
    from contactmimic.registry import make_env_cfg

    env = ContactEnv(make_env_cfg("motion-kick_chair", num_envs=2, num_threads=1))
    m = motion_command(env).state
    assert m.num_segments == 2 and m.augment.enabled
    _obs, reward, _, _ = env.step(torch.zeros(2, env.num_actions))
    assert torch.isfinite(reward).all()
    env.close()


def test_motion_set_treats_inflated_files_as_pairs(tmp_path, monkeypatch):
    from contactmimic.motion.library.sitting import sitting_clip
    from contactmimic.registry import MOTIONS_ENV, task_ids

    clip = sitting_clip()
    clip.save(tmp_path / "sit.npz")
    clip.with_(contact_labels=np.zeros_like(clip.contact_labels)).save(tmp_path / "sit_inflated.npz")
    monkeypatch.setenv(MOTIONS_ENV, str(tmp_path))
    ids = task_ids()
    assert "track-sit" in ids and f"track-set-{tmp_path.name}" in ids
    from contactmimic.registry import get_task

    assert "1 clips" in get_task(f"track-set-{tmp_path.name}").description
