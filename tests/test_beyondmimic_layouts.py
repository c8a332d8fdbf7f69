"""Every BeyondMimic-style npz layout gives the same clip as the canonical one: the root pose is
found by name (a leading ``world`` body is dropped and reported), the floating base may lead
``joint_pos``/``joint_vel``, joints map by name, one object may be (T, 3) and named by its body."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.assets.g1.robot import g1_spec, home_qpos
from contactmimic.motion.beyondmimic import import_beyondmimic
from contactmimic.motion.kinematics import Robot, clip_from_joints

T = 12


@pytest.fixture(scope="module")
def robot():
    return Robot.from_model(g1_spec().compile())


@pytest.fixture(scope="module")
def source(robot):
    """A clip by FK: the home pose, joints swinging, the root walking and turning."""
    rng = np.random.default_rng(0)
    model = robot.model
    home = home_qpos(model)
    joints = np.array([home[model.jnt_qposadr[model.joint(j).id]] for j in robot.joint_names])
    joint_pos = joints + 0.2 * np.sin(np.linspace(0, 2, T))[:, None] * rng.uniform(-1, 1, len(joints))
    yaw = np.linspace(0, 0.6, T)
    root_quat = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    root_pos = np.stack([np.linspace(0, 0.3, T), np.zeros(T), np.full(T, 0.78)], axis=1)
    return clip_from_joints(
        robot,
        fps=50.0,
        root_pos=root_pos,
        root_quat=root_quat,
        joint_pos=joint_pos,
        joint_names=robot.joint_names,
        source="test",
    )


def _canonical(clip) -> dict:
    return {
        "fps": np.array([50.0]),
        "joint_names": np.array(clip.joint_names),
        "joint_pos": clip.joint_pos,
        "joint_vel": clip.joint_vel,
        "body_names": np.array(clip.body_names),
        "body_pos_w": clip.body_pos_w,
        "body_quat_w": clip.body_quat_w,
        "body_lin_vel_w": clip.body_lin_vel_w,
        "body_ang_vel_w": clip.body_ang_vel_w,
    }


def _same(a, b) -> None:
    for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "body_pos_w", "body_quat_w"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)


def _load(tmp_path, arrays: dict, robot, name: str):
    path = tmp_path / f"{name}.npz"
    np.savez(path, **arrays)
    return import_beyondmimic(path, robot)


def test_a_leading_world_body_is_dropped_and_the_root_found_by_name(tmp_path, robot, source):
    canonical, _ = _load(tmp_path, _canonical(source), robot, "canonical")
    arrays = _canonical(source)
    arrays["body_names"] = np.array(["world", *source.body_names])
    for key in ("body_pos_w", "body_lin_vel_w", "body_ang_vel_w"):
        arrays[key] = np.concatenate([np.zeros((T, 1, 3)), arrays[key]], axis=1)
    arrays["body_quat_w"] = np.concatenate([np.tile([1.0, 0, 0, 0], (T, 1, 1)), arrays["body_quat_w"]], axis=1)
    clip, report = _load(tmp_path, arrays, robot, "world_first")
    assert report.dropped_bodies == ["world"] and "root pose from body 'pelvis'" in report.derived
    np.testing.assert_array_equal(clip.root_pos[0], source.body_pos_w[0, 0])  # the source's pelvis, exactly
    _same(clip, canonical)


def test_the_floating_base_first_in_joint_pos_and_joint_vel(tmp_path, robot, source):
    canonical, _ = _load(tmp_path, _canonical(source), robot, "canonical")
    arrays = _canonical(source)
    root_vel = np.concatenate([source.body_lin_vel_w[:, 0], source.body_ang_vel_w[:, 0]], axis=1)
    arrays["joint_pos"] = np.concatenate([source.root_pos, source.root_quat, source.joint_pos], axis=1)  # (T, 36)
    arrays["joint_vel"] = np.concatenate([root_vel, source.joint_vel], axis=1)  # (T, 35)
    for key in ("body_names", "body_pos_w", "body_quat_w", "body_lin_vel_w", "body_ang_vel_w"):
        del arrays[key]
    clip, report = _load(tmp_path, arrays, robot, "base_first")
    assert "root pose from joint_pos[:, :7]" in report.derived
    _same(clip, canonical)


def test_joints_in_another_order_map_by_name(tmp_path, robot, source):
    canonical, _ = _load(tmp_path, _canonical(source), robot, "canonical")
    arrays = _canonical(source)
    order = np.random.default_rng(1).permutation(len(source.joint_names))
    arrays["joint_names"] = np.array(source.joint_names)[order]
    arrays["joint_pos"], arrays["joint_vel"] = source.joint_pos[:, order], source.joint_vel[:, order]
    clip, _ = _load(tmp_path, arrays, robot, "shuffled")
    _same(clip, canonical)


def test_one_object_as_a_plain_array_named_by_its_body(tmp_path, robot, source):
    arrays = _canonical(source)
    box = np.stack([np.linspace(0.5, 0.6, T), np.zeros(T), np.full(T, 0.4)], axis=1)
    arrays["body_names"] = np.array([*source.body_names, "box_link"])
    for key in ("body_pos_w", "body_lin_vel_w", "body_ang_vel_w"):
        arrays[key] = np.concatenate([arrays[key], np.zeros((T, 1, 3))], axis=1)
    arrays["body_pos_w"][:, -1] = box
    arrays["body_quat_w"] = np.concatenate([arrays["body_quat_w"], np.tile([1.0, 0, 0, 0], (T, 1, 1))], axis=1)
    arrays["object_pos_w"], arrays["object_quat_w"] = box, np.tile([1.0, 0, 0, 0], (T, 1))  # (T, 3), (T, 4)
    clip, report = _load(tmp_path, arrays, robot, "object")
    assert clip.object_names == ("box",) and clip.object_pos_w.shape == (T, 1, 3)
    np.testing.assert_allclose(clip.object_pos_w[:, 0], box)
    assert report.dropped_bodies == ["box_link"]
