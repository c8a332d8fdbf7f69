"""Clips with props: labels derived at import (equal to the built-in clip's), scenes rebuilt from
a clip file, tasks registered per clip and per motion set."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest
import torch

from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.motion.clip import MotionClip
from contactmimic.motion.library.sitting import CHAIR, CHAIR_POS, sitting_clip
from contactmimic.motion.scene import clip_props, parse_prop

CHAIR_ARG = (
    f"chair:width={CHAIR.width},depth={CHAIR.depth},height={CHAIR.height},"
    f"backrest_height={CHAIR.backrest_height},thickness={CHAIR.thickness}@{','.join(map(str, CHAIR_POS))}"
)


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """The sitting motion as a bare GMR file, imported with the chair given on the command line."""
    from contactmimic.cli import main

    tmp = tmp_path_factory.mktemp("clips")
    clip = sitting_clip()
    with open(tmp / "sit.pkl", "wb") as f:
        pickle.dump(
            {
                "fps": clip.fps,
                "root_pos": clip.root_pos,
                "root_rot": clip.root_quat[:, [1, 2, 3, 0]],
                "dof_pos": clip.joint_pos,
            },
            f,
        )
    out = tmp / "set" / "sit_a.npz"
    out.parent.mkdir()
    assert main(["motion", "import", str(tmp / "sit.pkl"), "--out", str(out), "--prop", CHAIR_ARG]) == 0
    return out


def test_labels_derived_at_import_equal_the_built_in_clips(imported, capsys):
    clip, built_in = MotionClip.load(imported), sitting_clip()
    assert clip.part_names == built_in.part_names and clip.object_names == ("chair",)
    np.testing.assert_array_equal(clip.contact_labels, built_in.contact_labels)
    np.testing.assert_allclose(clip.contact_points_w, built_in.contact_points_w, atol=1e-9)
    assert clip_props(clip) == [replace(CHAIR, name="chair")]  # the file rebuilds its own chair


def test_prop_arguments_fail_clearly():
    with pytest.raises(ConfigError, match="PropCfg field"):
        parse_prop("chair:colour=red")
    with pytest.raises(ConfigError, match="prop kind"):
        parse_prop("sofa")
    with pytest.raises(ConfigError, match=r"3 \(x,y,z\)"):
        parse_prop("box@1,2")
    assert parse_prop("box:free=true,height=0.2@0.5,0,0")[0].free


def test_tasks_per_clip_and_per_motion_set(imported, monkeypatch):
    from contactmimic.envs.mixed import MixedEnv, make_env
    from contactmimic.registry import MOTIONS_ENV, make_env_cfg, task_ids

    MotionClip.load(imported).save(imported.parent / "sit_b.npz")
    monkeypatch.setenv(MOTIONS_ENV, str(imported.parent))
    assert {"track-sit_a", "track-sit_b", "track-set-set"} <= set(task_ids())
    env = make_env(make_env_cfg("track-set-set", num_envs=4, num_threads=1))
    try:
        assert isinstance(env, MixedEnv) and env.num_envs == 4
        _, rewards, _, _ = env.step(torch.zeros(4, env.num_actions))
        assert rewards.shape == (4,) and torch.isfinite(rewards).all()
    finally:
        env.close()
    monkeypatch.setenv(MOTIONS_ENV, str(imported.parent / "missing"))
    with pytest.raises(ConfigError, match="not a directory"):
        task_ids()


def test_clip_without_props_is_keypoint_only(imported, tmp_path):
    from contactmimic.envs.env import ContactEnv
    from contactmimic.tasks.humanoid.config import tracking_env_cfg

    bare = MotionClip.load(imported)
    bare = bare.with_(
        object_names=(),
        object_pos_w=np.zeros((bare.num_frames, 0, 3)),
        object_quat_w=np.zeros((bare.num_frames, 0, 4)),
        object_geometry={},
        contact_body_names=(),
        part_names=(),
        contact_labels=np.zeros((bare.num_frames, 0, 0), bool),
        contact_frame_links=(),
        contact_points_w=np.zeros((0, 0, 0, 3)),
        contact_points_b=np.zeros((0, 0, 0, 3)),
    )
    cfg = with_sim(tracking_env_cfg(bare.save(tmp_path / "bare.npz")), num_envs=2, num_threads=1)
    assert "contact_match" not in cfg.rewards and "contact_command" not in cfg.observations["actor"].terms
    env = ContactEnv(cfg)
    try:
        env.step(torch.zeros(2, env.num_actions))
    finally:
        env.close()
