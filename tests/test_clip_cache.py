"""The disk cache of authored clips: a second process reads what the first solved, a change of the
source or of the key solves again, a broken file is replaced, ``off`` never touches the disk, and
the library keys each variant apart."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from contactmimic.motion import clip_cache
from contactmimic.motion.clip import MotionClip


def _clip(shift: float = 0.0) -> MotionClip:
    """Two frames of one joint and one body: small enough to write in a test, every array filled."""
    quat = np.array([[1.0, 0.0, 0.0, 0.0]] * 2)
    return MotionClip(
        fps=50.0,
        joint_names=("knee",),
        body_names=("pelvis",),
        root_pos=np.array([[0.0, 0.0, 0.8], [0.01 + shift, 0.0, 0.8]]),
        root_quat=quat,
        joint_pos=np.array([[0.1], [0.2]]),
        joint_vel=np.array([[5.0], [5.0]]),
        body_pos_w=np.array([[[0.0, 0.0, 0.8]], [[0.01 + shift, 0.0, 0.8]]]),
        body_quat_w=quat[:, None],
        body_lin_vel_w=np.full((2, 1, 3), 0.5),
        body_ang_vel_w=np.zeros((2, 1, 3)),
        source="test",
    )


class Author:
    """Counts its calls; ``fail`` makes a call an error (the cache must not author)."""

    def __init__(self, clip: MotionClip, fail: bool = False) -> None:
        self.clip, self.fail, self.calls = clip, fail, 0

    def __call__(self) -> MotionClip:
        self.calls += 1
        if self.fail:
            raise AssertionError("authored although the cache holds the clip")
        return self.clip


def _same(a: MotionClip, b: MotionClip) -> None:
    assert a.joint_names == b.joint_names and a.body_names == b.body_names and a.fps == b.fps
    for name in ("root_pos", "root_quat", "joint_pos", "joint_vel", "body_pos_w", "body_lin_vel_w"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_second_call_reads_the_file_the_first_wrote(tmp_path, monkeypatch):
    monkeypatch.setenv(clip_cache.CACHE_ENV, str(tmp_path))
    first = Author(_clip())
    _same(clip_cache.cached_clip("walk", first, digest="a" * 64), _clip())
    assert first.calls == 1 and list(tmp_path.glob("walk-*.npz"))
    _same(clip_cache.cached_clip("walk", Author(_clip(), fail=True), digest="a" * 64), _clip())
    other_source, other_key = Author(_clip(0.5)), Author(_clip(0.7))
    _same(clip_cache.cached_clip("walk", other_source, digest="b" * 64), _clip(0.5))
    _same(clip_cache.cached_clip("walk_inflated", other_key, digest="a" * 64), _clip(0.7))
    assert other_source.calls == other_key.calls == 1


def test_a_broken_file_is_authored_again_and_replaced(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv(clip_cache.CACHE_ENV, str(tmp_path))
    path = clip_cache.cache_path(tmp_path, "walk", "c" * 64)
    path.write_bytes(b"not a zip file")
    author = Author(_clip())
    with caplog.at_level(logging.WARNING):
        _same(clip_cache.cached_clip("walk", author, digest="c" * 64), _clip())
    assert author.calls == 1 and "does not load" in caplog.text
    _same(MotionClip.load(path), _clip())


def test_off_and_an_unwritable_folder_still_give_the_clip(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv(clip_cache.CACHE_ENV, "off")
    assert clip_cache.cache_dir() is None
    author = Author(_clip())
    for _ in range(2):
        _same(clip_cache.cached_clip("walk", author, digest="d" * 64), _clip())
    assert author.calls == 2
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv(clip_cache.CACHE_ENV, str(blocker / "clips"))  # a folder that cannot be made
    with caplog.at_level(logging.WARNING):
        _same(clip_cache.cached_clip("walk", Author(_clip()), digest="d" * 64), _clip())
    assert "cannot write" in caplog.text
    monkeypatch.delenv(clip_cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert clip_cache.cache_dir() == tmp_path / "xdg" / "contactmimic" / "clips"


def test_the_digest_follows_the_code_and_the_robot_but_not_other_files(tmp_path):
    root = tmp_path / "pkg"
    (root / "motion").mkdir(parents=True)
    (root / "assets" / "g1").mkdir(parents=True)
    (root / "policies").mkdir()
    (root / "motion" / "authoring.py").write_text("X = 1\n")
    (root / "assets" / "g1" / "robot.xml").write_text("<mujoco/>")
    (root / "policies" / "p.onnx").write_bytes(b"weights")
    digests = [clip_cache.source_digest.__wrapped__(root)]
    (root / "policies" / "p.onnx").write_bytes(b"other weights")  # not what a clip depends on
    digests.append(clip_cache.source_digest.__wrapped__(root))
    (root / "motion" / "authoring.py").write_text("X = 2\n")
    digests.append(clip_cache.source_digest.__wrapped__(root))
    (root / "assets" / "g1" / "robot.xml").write_text("<mujoco model='g1'/>")
    digests.append(clip_cache.source_digest.__wrapped__(root))
    assert digests[0] == digests[1] and len(set(digests)) == 3
    assert len(clip_cache.source_digest()) == 64  # the package's own


@pytest.mark.parametrize(
    ("options", "key"),
    [
        ({}, "sit_and_squat"),
        ({"inflated": True}, "sit_and_squat_inflated"),
        ({"inflated": True, "on_feet": True}, "sit_and_squat_inflated_on_feet"),
        ({"balance_lead_s": 0.4}, "sit_and_squat_lead0.4"),
        ({"balance_lead_s": 0.4, "balance_margin": 0.07}, "sit_and_squat_lead0.4_margin0.07"),
        (
            {"inflated": True, "balance_lead_s": 0.4, "balance_margin": 0.07},
            "sit_and_squat_inflated_lead0.4_margin0.07",
        ),
        (
            {"balance_lead_s": 0.4, "balance_margin": 0.07, "balance_from_s": 4.4},
            "sit_and_squat_lead0.4_margin0.07_from4.4",
        ),
    ],
)
def test_the_library_keys_each_variant_apart(monkeypatch, options, key):
    from contactmimic.motion.library import library_clip

    keys = []
    monkeypatch.setattr(clip_cache, "cached_clip", lambda k, author: keys.append(k) or "clip")
    assert library_clip.__wrapped__("sit_and_squat", **options) == "clip"  # past the per-process cache
    assert keys == [key]
