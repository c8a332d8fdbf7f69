"""The HUMOTO importer on a small synthetic sequence in HUMOTO's layout: the built-in sitting clip's
joint centres, scaled up to a 1.3x performer at 30 fps, with the chair as a HUMOTO object. Retargeted
back, the robot must sit on the (scaled-back) chair again, close to the original keypoints."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest

from contactmimic.assets.g1.robot import ROOT_JOINT
from contactmimic.errors import ConfigError
from contactmimic.motion.authoring import ik_model
from contactmimic.motion.humoto import BONES, PREFIX, import_humoto, load_humoto
from contactmimic.motion.library.sitting import CHAIR, CHAIR_POS, sitting_clip

PERFORMER = 1.3


def _synthetic_sequence(path) -> None:
    clip = sitting_clip()
    model = ik_model([])
    data = mujoco.MjData(model)
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    adr = [model.jnt_qposadr[model.joint(n).id] for n in clip.joint_names]
    frames = []
    for t in range(0, clip.num_frames, 5):  # 50 fps -> every 5th frame: 10 fps, then duplicated to 30 fps below
        data.qpos[root : root + 3], data.qpos[root + 3 : root + 7] = clip.root_pos[t], clip.root_quat[t]
        data.qpos[adr] = clip.joint_pos[t]
        mujoco.mj_kinematics(model, data)
        frames.append(
            {
                PREFIX + bone: [1.0, 0.0, 0.0, 0.0, *(data.site(site).xpos * PERFORMER)]
                for bone, (site, _, _) in BONES.items()
            }
        )
    # linear interpolation to 30 fps of a 4 s motion
    times = np.arange(len(frames)) * 5 / 50.0
    out_t = np.arange(0.0, times[-1] + 1e-9, 1 / 30.0)
    armature = []
    for t in out_t:
        i = min(int(t * 10), len(frames) - 2)
        w = t * 10 - i
        armature.append({k: list((1 - w) * np.array(frames[i][k]) + w * np.array(frames[i + 1][k])) for k in frames[0]})
    chair = [[1.0, 0.0, 0.0, 0.0, *(np.array(CHAIR_POS) * PERFORMER)] for _ in out_t]
    path.mkdir()
    with open(path / f"{path.name}.pkl", "wb") as f:
        pickle.dump({"armature": armature, "objects": {"chair": chair}}, f)


def _human_chair():
    import dataclasses

    return dataclasses.replace(
        CHAIR,
        **{f: getattr(CHAIR, f) * PERFORMER for f in ("width", "depth", "height", "backrest_height", "thickness")},
    )


def test_retargeted_sequence_sits_on_the_chair_again(tmp_path):
    seq = tmp_path / "sit_001"
    _synthetic_sequence(seq)
    clip = import_humoto(seq, {"chair": _human_chair()})
    original = sitting_clip()
    assert clip.fps == 50.0 and abs(clip.duration - original.duration) < 0.1
    assert clip.object_names == ("chair",)
    assert clip.object_geometry["chair"]["height"] == pytest.approx(CHAIR.height, rel=0.02)  # scaled back
    pelvis, seat = clip.contact_body_names.index("pelvis"), clip.part_names.index("seat")
    assert not clip.contact_labels[0].any()  # standing: nothing touches
    assert clip.contact_labels[-1, pelvis, seat]  # seated on the seat again
    n = min(clip.num_frames, original.num_frames)
    rows = [original.body_names.index(b) for b in ("pelvis", "torso_link", "left_knee_link", "right_ankle_roll_link")]
    dist = np.linalg.norm(clip.body_pos_w[:n, rows] - original.body_pos_w[:n, rows], axis=-1)
    assert dist.mean() < 0.05, dist.mean()
    seated_o, seated_r = original.contact_labels[:n, pelvis, seat], clip.contact_labels[:n, pelvis, seat]
    assert (seated_o == seated_r).mean() > 0.9


def test_bad_humoto_files_fail_clearly(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_humoto(tmp_path / "nothing.pkl")
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(pickle.dumps({"armature": [{"mixamorig:Hips": [1, 0, 0, 0, 0, 0, 1]}] * 3, "objects": {}}))
    with pytest.raises(ConfigError, match="lacks bones"):
        load_humoto(bad)
    bad.write_bytes(pickle.dumps({"frames": []}))
    with pytest.raises(ConfigError, match="armature"):
        load_humoto(bad)
    bad.write_bytes(pickle.dumps({"armature": [], "objects": {}, "x": ConfigError("boom")}))
    with pytest.raises(ConfigError, match="not loaded"):
        load_humoto(bad)
    seq = tmp_path / "sit_002"
    _synthetic_sequence(seq)
    with pytest.raises(ConfigError, match="chair"):
        import_humoto(seq, {})


def test_cli_imports_a_humoto_sequence(tmp_path, capsys):
    import json

    from contactmimic.cli import main
    from contactmimic.motion.clip import MotionClip

    seq = tmp_path / "sit_003"
    _synthetic_sequence(seq)
    c = _human_chair()
    prop = (
        f"chair:width={c.width},depth={c.depth},height={c.height},backrest_height={c.backrest_height},"
        f"thickness={c.thickness}"
    )
    assert main(["motion", "import", str(seq), "--out", str(tmp_path / "sit.npz"), "--prop", prop]) == 0
    assert json.loads(capsys.readouterr().out)["format"] == "humoto"
    assert MotionClip.load(tmp_path / "sit.npz").contact_labels.any()
