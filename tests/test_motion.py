"""Motion clips: schema round trips, importers map by name and fail clearly on bad input."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.assets.g1.robot import g1_spec
from contactmimic.errors import ConfigError
from contactmimic.motion.beyondmimic import import_beyondmimic
from contactmimic.motion.clip import MotionClip, clip_arrays_equal
from contactmimic.motion.importers import import_motion
from contactmimic.motion.kinematics import Robot, clip_from_joints
from contactmimic.motion.lafan import import_lafan_csv


@pytest.fixture(scope="module")
def robot():
    return Robot.from_model(g1_spec().compile())


def _synthetic(robot, frames=40, fps=50.0) -> MotionClip:
    t = np.arange(frames) / fps
    root_pos = np.stack([0.3 * t, 0 * t, 0.78 + 0.02 * np.sin(2 * t)], axis=1)
    yaw = 0.5 * t
    root_quat = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], axis=1)
    joints = 0.2 * np.sin(np.outer(t, np.linspace(1, 3, len(robot.joint_names))))
    return clip_from_joints(
        robot,
        fps=fps,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joints,
        joint_names=robot.joint_names,
        source="synthetic",
    )


def test_clip_save_load_round_trip(robot, tmp_path):
    clip = _synthetic(robot)
    assert clip.body_names[0] == "pelvis" and len(clip.body_names) == 30
    np.testing.assert_allclose(clip.body_pos_w[:, 0], clip.root_pos, atol=1e-12)  # FK puts the pelvis at the root
    loaded = MotionClip.load(clip.save(tmp_path / "c.npz"))
    assert clip_arrays_equal(clip, loaded)
    assert not list(tmp_path.glob("*.tmp"))


def test_fk_velocities_match_motion(robot):
    clip = _synthetic(robot)
    np.testing.assert_allclose(clip.body_lin_vel_w[5:-5, 0, 0], 0.3, atol=1e-6)  # root moves at 0.3 m/s in x
    np.testing.assert_allclose(clip.body_ang_vel_w[:-1, 0, 2], 0.5, atol=1e-6)  # and yaws at 0.5 rad/s


def _write_beyondmimic(path, clip: MotionClip, **extra):
    np.savez(
        path,
        joint_pos=clip.joint_pos,
        joint_vel=clip.joint_vel,
        body_pos_w=clip.body_pos_w,
        body_quat_w=clip.body_quat_w,
        body_lin_vel_w=clip.body_lin_vel_w,
        body_ang_vel_w=clip.body_ang_vel_w,
        fps=np.array([clip.fps]),
        **extra,
    )


def test_beyondmimic_export_then_import_is_identity(robot, tmp_path):
    clip = _synthetic(robot)
    _write_beyondmimic(tmp_path / "bm.npz", clip)
    back, report = import_beyondmimic(tmp_path / "bm.npz", robot)
    for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w"):
        np.testing.assert_allclose(getattr(back, name), getattr(clip, name), atol=1e-12, err_msg=name)
    assert report.dropped_bodies == [] and report.mapped_joints == 29


def test_beyondmimic_names_are_mapped_not_positions(robot, tmp_path):
    clip = _synthetic(robot)
    perm = np.random.default_rng(0).permutation(29)
    names = np.array(robot.joint_names)[perm]
    extra_bodies = [*robot.body_names, "left_rubber_hand", "head_link"]  # bodies the model lacks
    pad = np.zeros((clip.num_frames, 2, 3))
    quat_pad = np.tile([1.0, 0, 0, 0], (clip.num_frames, 2, 1))
    np.savez(
        tmp_path / "names.npz",
        joint_pos=clip.joint_pos[:, perm],
        joint_names=names,
        fps=np.array([50.0]),
        body_names=np.array(extra_bodies),
        body_pos_w=np.concatenate([clip.body_pos_w, pad], 1),
        body_quat_w=np.concatenate([clip.body_quat_w, quat_pad], 1),
        body_lin_vel_w=np.concatenate([clip.body_lin_vel_w, pad], 1),
        body_ang_vel_w=np.concatenate([clip.body_ang_vel_w, pad], 1),
    )
    back, report = import_motion(tmp_path / "names.npz", robot)
    np.testing.assert_allclose(back.joint_pos, clip.joint_pos, atol=1e-12)
    assert report.dropped_bodies == ["left_rubber_hand", "head_link"]
    np.testing.assert_allclose(back.body_pos_w, clip.body_pos_w, atol=1e-12)


def test_root_in_joint_pos_and_bad_files_fail_clearly(robot, tmp_path):
    clip = _synthetic(robot)
    both = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_pos], axis=1)
    np.savez(tmp_path / "root.npz", joint_pos=both, fps=np.array([50.0]))
    back, report = import_beyondmimic(tmp_path / "root.npz", robot)
    np.testing.assert_allclose(back.body_pos_w, clip.body_pos_w, atol=1e-9)
    assert "body poses by forward kinematics" in report.derived
    # xyzw quaternions read as wxyz are still unit: the schema cannot see that; non-unit ones it rejects
    bad = clip.with_(root_quat=clip.root_quat * 1.1)
    with pytest.raises(ConfigError, match="non-unit quaternions"):
        bad.validate()
    with pytest.raises(ConfigError, match="non-finite"):
        clip.with_(joint_pos=np.where(np.arange(29) == 3, np.nan, clip.joint_pos)).validate()
    with pytest.raises(ConfigError, match="shape"):
        clip.with_(joint_vel=clip.joint_vel[:-1]).validate()
    np.savez(
        tmp_path / "names.npz",
        joint_pos=clip.joint_pos,
        fps=np.array([50.0]),
        joint_names=np.array(["knee", *robot.joint_names[1:]]),
        body_pos_w=clip.body_pos_w,
        body_quat_w=clip.body_quat_w,
    )
    with pytest.raises(ConfigError, match="knee"):
        import_beyondmimic(tmp_path / "names.npz", robot)
    with pytest.raises(ConfigError, match="no such file"):
        import_motion(tmp_path / "nope.npz", robot)
    with pytest.raises(ConfigError, match="unsupported"):
        import_motion(tmp_path / "x.bvh", robot)


def test_lafan_csv_resampled_with_slerp(robot, tmp_path):
    clip = _synthetic(robot, frames=31, fps=30.0)  # 1 s at 30 fps
    xyzw = clip.root_quat[:, [1, 2, 3, 0]]
    np.savetxt(tmp_path / "walk.csv", np.concatenate([clip.root_pos, xyzw, clip.joint_pos], axis=1), delimiter=",")
    back, _ = import_lafan_csv(tmp_path / "walk.csv", robot)
    assert back.fps == 50.0 and back.num_frames == 51
    np.testing.assert_allclose(back.root_quat[0], clip.root_quat[0], atol=1e-12)
    np.testing.assert_allclose(back.root_quat[-1], clip.root_quat[-1], atol=1e-12)
    yaw = 2 * np.arctan2(back.root_quat[:, 3], back.root_quat[:, 0])
    np.testing.assert_allclose(yaw, 0.5 * np.arange(51) / 50, atol=1e-9)  # slerp of a constant-rate yaw is exact
    np.savetxt(tmp_path / "short.csv", np.zeros((3, 10)), delimiter=",")
    with pytest.raises(ConfigError, match="columns"):
        import_lafan_csv(tmp_path / "short.csv", robot)


def test_cli_motion_import(robot, tmp_path, capsys):
    import json

    from contactmimic.cli import main

    clip = _synthetic(robot, frames=31, fps=30.0)
    rows = np.concatenate([clip.root_pos, clip.root_quat[:, [1, 2, 3, 0]], clip.joint_pos], axis=1)
    np.savetxt(tmp_path / "walk.csv", rows, delimiter=",")
    assert main(["motion", "import", str(tmp_path / "walk.csv"), "--out", str(tmp_path / "walk.npz")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["source_format"] == "lafan-csv" and report["frames"] == 51 and report["dropped_bodies"] == []
    assert MotionClip.load(tmp_path / "walk.npz").num_frames == 51
    assert main(["motion", "import", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "x.npz")]) == 2


def test_contact_points_round_trip_and_older_files_load(tmp_path):
    import json

    from contactmimic.motion.library.sitting import sitting_clip

    clip = sitting_clip()
    assert clip.contact_points_w.shape == (clip.num_frames, 12, 3, 3) and len(clip.contact_frame_links) == 12
    loaded = MotionClip.load(clip.save(tmp_path / "sit.npz"))
    assert clip_arrays_equal(clip, loaded) and loaded.contact_frame_links == clip.contact_frame_links
    # a file written before contact points existed (same schema, no such arrays) still loads, without them
    with np.load(tmp_path / "sit.npz") as data:
        arrays = {k: data[k] for k in data.files if not k.startswith("contact_points")}
    meta = json.loads(str(arrays["meta"]))
    del meta["contact_frame_links"]
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "old.npz", **arrays)
    old = MotionClip.load(tmp_path / "old.npz")
    assert old.contact_points_w.size == 0 and old.contact_frame_links == ()
    # points without one frame link per contact body fail clearly
    with pytest.raises(ConfigError, match="contact_frame_links"):
        clip.with_(contact_frame_links=clip.contact_frame_links[:3]).validate()


def _gmr_file(path, clip, fps=None, **extra):
    import pickle

    data = {
        "fps": fps or clip.fps,
        "root_pos": clip.root_pos,
        "root_rot": clip.root_quat[:, [1, 2, 3, 0]],
        "dof_pos": clip.joint_pos,
        "local_body_pos": None,
        "link_body_list": None,
    } | extra
    with open(path, "wb") as f:
        pickle.dump(data, f)
    return path


def test_gmr_pkl_round_trip_and_resampling(robot, tmp_path):
    clip = _synthetic(robot, frames=31, fps=50.0)
    imported, report = import_motion(_gmr_file(tmp_path / "m.pkl", clip), robot)
    assert report.source_format == "gmr-pkl" and clip_arrays_equal(
        clip.with_(source=imported.source), imported, atol=1e-9
    )
    # the same samples read as 30 fps: 1 s of motion, resampled to 51 frames at 50 fps
    slow, report = import_motion(_gmr_file(tmp_path / "s.pkl", clip, fps=30.0), robot)
    assert slow.num_frames == 51 and slow.fps == 50.0 and any("30 -> 50" in d for d in report.derived)
    np.testing.assert_allclose(slow.joint_pos[-1], clip.joint_pos[-1], atol=1e-12)


def test_gmr_pkl_bad_files_fail_clearly(robot, tmp_path):
    import os
    import pickle

    clip = _synthetic(robot, frames=10)
    with pytest.raises(ConfigError, match="expected"):
        import_motion(_gmr_file(tmp_path / "short.pkl", clip, dof_pos=clip.joint_pos[:, :20]), robot)
    with pytest.raises(ConfigError, match="lacks"):
        with open(tmp_path / "nokeys.pkl", "wb") as f:
            pickle.dump({"fps": 30}, f)
        import_motion(tmp_path / "nokeys.pkl", robot)

    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    with open(tmp_path / "evil.pkl", "wb") as f:
        pickle.dump({"fps": 30, "x": Evil()}, f)
    with pytest.raises(ConfigError, match="not loaded"):
        import_motion(tmp_path / "evil.pkl", robot)
