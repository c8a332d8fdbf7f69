"""The quasi-static balance check: numbers by hand on a standing G1, a clip that leans 10 cm behind
the heels fails, the library's motions pass, and the IK keeps the CoM over the support."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from contactmimic import quat
from contactmimic.assets.g1.robot import ROOT_JOINT, home_qpos, joint_order
from contactmimic.assets.g1.sites import SOLE_GEOMS
from contactmimic.motion.authoring import ik_model
from contactmimic.motion.balance import _geom_bottoms, check_balance, com_margin, signed_distance
from contactmimic.motion.kinematics import Robot, clip_from_joints


def test_signed_distance_by_hand():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert signed_distance(np.array([0.5, 0.5]), square) == pytest.approx(-0.5)
    assert signed_distance(np.array([0.5, 1.25]), square) == pytest.approx(0.25)
    assert signed_distance(np.array([2.0, 2.0]), square) == pytest.approx(np.sqrt(2))
    assert signed_distance(np.array([0.0, 0.3]), np.array([[0.0, 0.0], [0.0, 1.0]])) == pytest.approx(0.0)


def _tilted_clip(behind: float, seconds: float = 1.0):
    """The G1 in its home pose, tipped backwards about its heels so that its CoM lies ``behind`` m
    behind the rearmost heel point, held for ``seconds``."""
    model = ik_model([])
    data = mujoco.MjData(model)
    qpos = home_qpos(model)
    root = model.jnt_qposadr[model.joint(ROOT_JOINT).id]
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    root_body = int(model.jnt_bodyid[model.joint(ROOT_JOINT).id])
    com = data.subtree_com[root_body].copy()
    soles = [model.geom(f"{side}_{g}").id for side in ("left", "right") for g in SOLE_GEOMS]
    heel = float(np.concatenate([_geom_bottoms(model, data, g) for g in soles])[:, 0].min())
    # rotating by theta about the heel line (y axis at x = heel, z = 0) moves the CoM to x = heel - r sin(...)
    r = np.hypot(com[0] - heel, com[2])
    phi = np.arctan2(com[0] - heel, com[2])  # the CoM's lean ahead of the heel line
    theta = phi + np.arcsin(behind / r)  # pitch back until it is ``behind`` m behind the heels
    turn = quat.from_axis_angle((0.0, 1.0, 0.0), -theta)
    pivot = np.array([heel, 0.0, 0.0])
    pos = pivot + quat.rotate(turn, qpos[root : root + 3] - pivot)
    frames = int(seconds * 50) + 1
    joints = [qpos[model.jnt_qposadr[model.joint(j).id]] for j in joint_order()]
    return clip_from_joints(
        Robot.from_model(model, joint_order()),
        fps=50.0,
        root_pos=np.tile(pos, (frames, 1)),
        root_quat=np.tile(quat.mul(turn, qpos[root + 3 : root + 7]), (frames, 1)),
        joint_pos=np.tile(joints, (frames, 1)),
        joint_names=joint_order(),
        source="test",
    )


def test_standing_passes_and_leaning_ten_centimetres_behind_the_heels_fails():
    upright = _tilted_clip(behind=-0.05)  # 5 cm ahead of the heels: inside the feet
    assert check_balance(upright).passed and com_margin(upright).max() < 0
    leaning = _tilted_clip(behind=0.10)
    check = check_balance(leaning)
    assert not check.passed and check.longest_outside_s == pytest.approx(1.02)  # every frame, 51 at 50 fps
    assert check.max_outside_m == pytest.approx(0.10, abs=0.01)  # the heels' points are the support's back edge


@pytest.mark.slow
def test_the_built_in_motions_keep_their_balance():
    """All eleven: the single-support motions shift the pelvis over the stance foot before a foot
    lifts; the seated ones sit down through a squat over the feet and lean forward before rising."""
    from contactmimic.motion.library import MOTIONS, library_clip
    from contactmimic.motion.library.sitting import sitting_clip

    failed = {}
    for name, clip in [("sit-chair", sitting_clip())] + [(m, library_clip(m)) for m in MOTIONS]:
        check = check_balance(clip)
        if not check.passed:
            failed[name] = check.as_dict()
    assert not failed, failed


def test_motion_import_warns_about_a_clip_that_leans_behind_the_heels(tmp_path, capsys, caplog):
    """An imported clip gets the check as a warning (one line naming the file), not a refusal."""
    import json

    from contactmimic.cli import main

    src, out = tmp_path / "leaning.npz", tmp_path / "imported.npz"
    _tilted_clip(behind=0.10).save(src)
    with caplog.at_level("WARNING"):
        assert main(["motion", "import", str(src), "--out", str(out)]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["balance"]["balance_passed"] is False and out.is_file()
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert len(warnings) == 1 and str(out) in warnings[0] and "10 cm outside" in warnings[0]
    upright_src = tmp_path / "upright.npz"
    _tilted_clip(behind=-0.05).save(upright_src)
    caplog.clear()
    assert main(["motion", "import", str(upright_src), "--out", str(tmp_path / "ok.npz")]) == 0
    assert not [r for r in caplog.records if r.levelname == "WARNING"]


def test_a_seat_behind_the_heels_carries_the_clip_only_when_the_props_count():
    """``props=False`` (the feet alone, what a command of "off" leaves): a CoM 10 cm behind the heels
    is inside the support while a labelled seat point 10 cm further back counts, 10 cm outside
    without it."""
    from contactmimic.motion.authoring import clip_com

    leaning = _tilted_clip(behind=0.10)
    t = leaning.num_frames
    seat = clip_com(leaning) - np.array([0.10, 0.0, 0.0])  # (T, 3) a point behind the CoM, under the pelvis
    seated = leaning.with_(
        contact_body_names=("pelvis",),
        part_names=("seat",),
        contact_labels=np.ones((t, 1, 1), dtype=bool),
        contact_points_w=seat[:, None, None, :],
    )
    assert com_margin(seated).max() < 0
    assert com_margin(seated, props=False).max() == pytest.approx(0.10, abs=0.01)
    assert not check_balance(seated.with_(contact_labels=np.zeros((t, 1, 1), dtype=bool))).passed
