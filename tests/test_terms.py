"""Scene helpers and term-library numbers worked out by hand."""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import pytest
import torch

from contactmimic.contact import ContactState
from contactmimic.envs import ContactEnv, mdp
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg
from contactmimic.sim.spec import SensorIndex, add_joint_sensors, attach, scene_spec


def test_attach_prefixes_and_places_the_child():
    child = mujoco.MjSpec()
    base = child.worldbody.add_body(name="base", pos=[0, 0, 0.1])
    base.add_joint(name="hinge", type=mujoco.mjtJoint.mjJNT_HINGE)
    base.add_geom(size=[0.05, 0, 0])
    child.add_actuator(name="motor", target="hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    scene = scene_spec()
    attach(scene, child, prefix="robot/", pos=(1.0, 0.0, 0.0))
    add_joint_sensors(scene, ["robot/hinge"])
    model = scene.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.body("robot/base").xpos.tolist() == pytest.approx([1.0, 0.0, 0.1])
    assert model.actuator(0).name == "robot/motor"
    assert SensorIndex(model).slice("jointpos:robot/hinge") == slice(0, 1)
    with pytest.raises(ConfigError, match=r"Unknown joint 'hinge'\. Did you mean 'robot/hinge'"):
        add_joint_sensors(scene, ["hinge"])


def _fake_env(labels, forces, command) -> SimpleNamespace:
    state = ContactState(labels=labels, forces=forces, distances=torch.zeros_like(forces))
    return SimpleNamespace(contact=state, commands={"contact": command}, num_envs=labels.shape[0])


def test_contact_rewards_by_hand():
    labels = torch.tensor([[[True, False]], [[False, False]]])
    command = torch.tensor([[[True, True]], [[False, False]]])
    forces = torch.tensor([[[5.0, 0.0]], [[0.0, 0.0]]])
    env = _fake_env(labels, forces, command)
    assert mdp.contact_command_match(env).tolist() == [0.5, 1.0]
    # world 0: pad pressed with exactly the target (score 1), base commanded but untouched
    # (F = 0: exp(-((0 - 5) / 5)^2) = e^-1); mean over its 2 commanded pairs. World 1: none commanded.
    got = mdp.contact_force_tracking(env, target_force=5.0, sigma=5.0)
    assert got[0].item() == pytest.approx((1.0 + math.exp(-1.0)) / 2)
    assert got[1].item() == 0.0
    with pytest.raises(ConfigError, match="sigma must be > 0"):
        mdp.contact_force_tracking(env, target_force=5.0, sigma=0.0)
    with pytest.raises(ConfigError, match=r"No command 'force'; commands set by events: \['contact'\]"):
        mdp.contact_command_match(env, command="force")


def test_joint_limit_proximity_by_hand():
    env = ContactEnv(make_env_cfg("press", num_envs=2, num_threads=1))
    term = mdp.JointPosLimits(env, joints=("shoulder", "elbow"), margin=0.1)
    # shoulder range [-1, 2] -> soft [-0.7, 1.7]; elbow [0, 2.6] -> soft [0.26, 2.34]
    cols = env.sensors.columns(["jointpos:shoulder", "jointpos:elbow"])
    env.sensordata[:, cols] = torch.tensor([[1.9, 1.0], [0.0, 0.1]])
    assert term(env).tolist() == pytest.approx([0.2, 0.16], abs=1e-6)
    with pytest.raises(ConfigError, match="Unknown joint 'wrist'"):
        mdp.JointPosLimits(env, joints=("wrist",))


def test_action_terms_by_hand():
    env = SimpleNamespace(actions=torch.tensor([[1.0, 2.0]]), prev_actions=torch.tensor([[0.0, 4.0]]))
    assert mdp.action_l2(env).tolist() == [5.0]
    assert mdp.action_rate_l2(env).tolist() == [5.0]


def test_interval_ranges_are_checked():
    from contactmimic.envs.config import EventTermCfg
    from contactmimic.envs.mdp import PushRoot

    EventTermCfg(PushRoot, mode="interval", interval_s=(1.0, 3.0))
    with pytest.raises(ConfigError, match="low <= high"):
        EventTermCfg(PushRoot, mode="interval", interval_s=(3.0, 1.0))
