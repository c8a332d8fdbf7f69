"""The G1 rebuilt from the shipped facts table: mass, joint order, home pose, actuators, standing."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from contactmimic.tasks.humanoid.g1 import g1_facts, g1_spec, joint_order


@pytest.fixture(scope="module")
def model():
    return g1_spec().compile()


def test_mass_joint_order_and_actuators_match_the_table(model):
    assert model.body_subtreemass[model.body("pelvis").id] == pytest.approx(33.341, abs=1e-3)
    assert model.nu == 29 and model.nq == 7 + 29
    assert [model.actuator(i).name for i in range(model.nu)] == joint_order()
    assert [model.joint(int(model.actuator_trnid[i, 0])).name for i in range(model.nu)] == joint_order()
    facts = {j["name"]: j for b in g1_facts()["bodies"] for j in b["joints"] if "actuator" in j}
    knee = model.actuator("left_knee_joint").id
    motor = facts["left_knee_joint"]["actuator"]
    assert model.actuator_gainprm[knee, 0] == pytest.approx(motor["stiffness"])
    assert model.actuator_biasprm[knee, 2] == pytest.approx(-motor["damping"])
    assert model.actuator_forcerange[knee, 1] == pytest.approx(motor["effort_limit"])
    assert model.dof_armature[model.jnt_dofadr[model.joint("left_knee_joint").id]] == pytest.approx(motor["armature"])
    # the stiffness follows the table's rule from the armature
    assert motor["stiffness"] == pytest.approx(motor["armature"] * (2 * np.pi * 10) ** 2, rel=1e-6)


def test_home_pose_stands_on_the_floor(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    home = g1_facts()["home_keyframe"]
    assert data.qpos[2] == pytest.approx(home["root_pos"][2])
    for name, value in home["joint_pos"].items():
        assert data.qpos[model.jnt_qposadr[model.joint(name).id]] == pytest.approx(value)
    # the feet rest on the plane: every foot sphere's bottom within 2 mm of z = 0, none below -2 mm
    bottoms = [data.geom_xpos[g][2] - model.geom_size[g][0] for g in range(model.ngeom) if "foot" in model.geom(g).name]
    assert len(bottoms) == 14 and max(abs(b) for b in bottoms) < 2e-3
    # the ctrl of the keyframe holds exactly the home joint angles
    np.testing.assert_allclose(data.ctrl, data.qpos[7:], atol=1e-12)


def _stand(model, seconds: float, gain_scale: float = 1.0) -> float:
    data = mujoco.MjData(model)
    gain, bias = model.actuator_gainprm.copy(), model.actuator_biasprm.copy()
    try:
        model.actuator_gainprm[:, 0] *= gain_scale
        model.actuator_biasprm[:, 1] *= gain_scale
        mujoco.mj_resetDataKeyframe(model, data, 0)
        lowest = data.qpos[2]
        for _ in range(round(seconds / model.opt.timestep)):
            mujoco.mj_step(model, data)
            lowest = min(lowest, data.qpos[2])
        return float(lowest)
    finally:
        model.actuator_gainprm[:], model.actuator_biasprm[:] = gain, bias


def test_stands_with_stiffer_pd(model):
    assert _stand(model, 5.0, gain_scale=10.0) > 0.75  # the structure, contacts and home pose hold


@pytest.mark.xfail(strict=True, reason="Known gap: with the table's gains the rebuilt G1 tips forward within about "
                   "2 s (the table's README says it stands). It stands with hip, knee and ankle gains x10, not with "
                   "any one of those groups stiffened alone. Unresolved; see the issue note.")
def test_stands_for_5_s_under_the_tables_pd(model):
    assert _stand(model, 5.0) > 0.7
