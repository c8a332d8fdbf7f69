"""The G1 rebuilt from the shipped facts table: mass, joint order, home pose, actuators, standing
(why joint PD alone cannot, and that it does with the ankle balance feedback)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from balance import AnkleBalance, stability_margin
from contactmimic.assets.g1.robot import DECIMATION, g1_facts, g1_spec, joint_order
from contactmimic.errors import ConfigError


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


def _stand(model, seconds: float, balance: AnkleBalance | None = None) -> tuple[float, float]:
    """Lowest pelvis height and largest centre-of-mass offset from the feet over ``seconds``."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    lowest, worst = data.qpos[2], 0.0
    probe = AnkleBalance(model)
    for step in range(round(seconds / model.opt.timestep)):
        if balance is not None and step % DECIMATION == 0:
            data.ctrl[:] = balance.ctrl(data)
        mujoco.mj_step(model, data)
        lowest, worst = min(lowest, data.qpos[2]), max(worst, float(np.linalg.norm(probe.offset(data))))
    return float(lowest), worst


def test_pd_alone_cannot_hold_the_ankle_mode(model):
    # the physical reason the table's gains alone do not stand: gravity's tipping stiffness about the
    # ankles (M g h) is several times the two ankle-pitch servos' stiffness
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    margin = stability_margin(model, data)
    assert margin["ankle_stiffness"] == pytest.approx(2 * 28.5012462)
    assert margin["com_height_above_ankle"] == pytest.approx(0.635, abs=0.01)
    assert margin["gravity_stiffness"] == pytest.approx(33.341 * 9.81 * margin["com_height_above_ankle"], rel=1e-3)
    assert margin["gravity_stiffness"] > 3 * margin["ankle_stiffness"]
    # and so, from the home keyframe (centre of mass ahead of the ankles), open-loop PD falls
    lowest, _ = _stand(model, 3.0)
    assert lowest < 0.3


def test_stands_for_5_s_under_the_tables_pd_with_ankle_balance(model):
    lowest, worst = _stand(model, 5.0, AnkleBalance(model))
    home_height = g1_facts()["home_keyframe"]["root_pos"][2]
    assert lowest > home_height - 0.03  # upright: the pelvis sags by less than 3 cm (the knees' PD sag)
    assert worst < 0.05  # the centre of mass stays over the feet (it starts 3.4 cm ahead of their middle)


def test_ankle_balance_rejects_a_model_without_the_g1():
    spec = mujoco.MjSpec()
    spec.worldbody.add_body(name="b", mass=1.0, inertia=[1, 1, 1]).add_joint(name="j")
    with pytest.raises(ConfigError, match="ankle actuators"):
        AnkleBalance(spec.compile())
