"""The DragMesh-2 world: hand topology, objects that stay still alone and open only through contact,
the task's success and detachment on hand-built states, its observation and action contract."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import torch

from contactmimic.assets import smplx_hand as hand_mod
from contactmimic.assets.articulated.objects import NOMINAL_DAMPING, with_dynamics
from contactmimic.assets.articulated.settle import settle_check
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.sim.backend import WorldParam
from contactmimic.tasks.articulated import DEFAULT_OBJECTS, articulated_env_cfg, object_spec, with_fixed_damping
from contactmimic.tasks.articulated import mdp as task_mdp
from contactmimic.tasks.articulated.config import success_threshold
from contactmimic.tasks.articulated.demo import compute_grasp, demo_trajectory
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX, articulated_spec

SMPLX_RIGHT_HAND = ["right_wrist"] + [
    f"right_{f}{i}" for f in ("index", "middle", "pinky", "ring", "thumb") for i in (1, 2, 3)
]


def test_hand_has_51_actuated_dof_with_smplx_names():
    model = hand_mod.hand_spec().compile()
    assert model.nu == model.nv == model.njnt == 51
    bodies = sorted(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, model.nbody))
    assert bodies == sorted(SMPLX_RIGHT_HAND)
    joints = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)]
    actuators = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    assert joints == actuators == list(hand_mod.JOINT_NAMES)
    # every actuator drives its own joint, so the action order is the joint order
    assert model.actuator_trnid[:, 0].tolist() == list(range(51))
    for body in SMPLX_RIGHT_HAND[1:]:
        assert {f"{body}_{a}" for a in ("abd", "flex", "twist")} <= set(joints)


def test_hand_floats_and_holds_its_pose():
    model = hand_mod.hand_spec().compile()
    data = mujoco.MjData(model)
    for _ in range(500):  # 1 s at the default 2 ms timestep, targets at zero
        mujoco.mj_step(model, data)
    assert np.abs(data.qpos[:3]).max() < 1e-3  # gravity compensation: the wrist does not sag


def test_wrist_inverse_is_exact():
    model = hand_mod.hand_spec().compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])
        data.qpos[:] = 0.0
        data.qpos[:6] = q
        mujoco.mj_kinematics(model, data)
        wid = model.body(hand_mod.WRIST).id
        got = hand_mod.wrist_qpos_from_pose(data.xpos[wid], data.xmat[wid].reshape(3, 3))
        np.testing.assert_allclose(got, q, atol=1e-9)
    with pytest.raises(ConfigError, match="ry"):
        hand_mod.wrist_qpos_from_pose(np.zeros(3), np.array([[0, 0, -1.0], [0, 1, 0], [1, 0, 0]]))


@pytest.mark.parametrize("name", list(DEFAULT_OBJECTS))
def test_object_settles_and_opens_only_through_contact(name):
    spec, info = object_spec(DEFAULT_OBJECTS[name])
    report = settle_check(spec, info.joint, (0.0, info.demo_opening))
    assert report.passed, report.reason
    grasp = compute_grasp(spec, info)
    demo = demo_trajectory(spec, info, grasp)
    assert demo.hand_qpos.shape == (len(demo.part_q), 51)
    assert demo.part_q[-1] == pytest.approx(info.demo_opening)

    # the replay checks that only contact moves the part, at the reference's light damping (10): under
    # the calibrated load an open-loop replay lags by design (test_dragmesh_eval checks the calibration)
    light_spec, _ = object_spec(with_dynamics(DEFAULT_OBJECTS[name], damping=10.0))

    def replay(fingers_closed: bool) -> float:
        model = articulated_spec(light_spec, info, grasp.mount).compile()
        data = mujoco.MjData(model)
        data.qpos[:] = grasp.qpos
        if not fingers_closed:
            fingers = [model.jnt_qposadr[model.joint(j).id] for j in hand_mod.FINGER_JOINTS]
            data.qpos[fingers] = 0.0
        mujoco.mj_forward(model, data)
        adr = model.jnt_qposadr[model.joint(OBJECT_PREFIX + info.joint).id]
        for frame in demo.hand_qpos:
            data.ctrl[:6] = frame[:6]
            data.ctrl[6:] = frame[6:] if fingers_closed else 0.0
            for _ in range(10):
                mujoco.mj_step(model, data)
        return float(data.qpos[adr])

    assert replay(True) == pytest.approx(info.demo_opening, rel=0.10)
    assert replay(False) < 0.2 * info.demo_opening  # an open hand slides off: only contact moves the part


@pytest.fixture(scope="module")
def env():
    env = ContactEnv(with_sim(articulated_env_cfg(object="drawer_wide"), num_envs=4, num_threads=1))
    yield env
    env.close()


def _set_state(env: ContactEnv, qpos: torch.Tensor) -> None:
    ids = torch.arange(env.num_envs)
    env.sim.reset(
        ids,
        qpos=qpos,
        qvel=torch.zeros(env.num_envs, env.model.nv, dtype=torch.float64),
        ctrl=env.default_ctrl.repeat(env.num_envs, 1),
    )
    env.sync_sensors()


def test_observation_and_action_contract(env):
    obs = env.get_observations()
    assert tuple(obs["actor"].shape) == (4, 118)
    assert tuple(obs["history"].shape) == (4, 16, 102)
    assert tuple(obs["critic"].shape) == (4, 131)
    # relative actions: targets = the joints' positions before the step + 0.05 a (clipped to [-1, 1])
    joint_cols = env.sensors.columns([f"jointpos:{j}" for j in hand_mod.JOINT_NAMES])
    before = env.sim.qpos[:, env._joint_qpos_adr].double().clone()
    torch.testing.assert_close(before.float(), env.sensordata[:, joint_cols])
    action = torch.zeros(4, 51)
    action[:, 0] = 1.0
    action[:, 1] = -7.0  # clipped to -1 before scaling
    env.step(action)
    np.testing.assert_allclose(env.targets[:, 0], before[:, 0] + 0.05, atol=1e-9)
    np.testing.assert_allclose(env.targets[:, 1], before[:, 1] - 0.05, atol=1e-9)
    np.testing.assert_allclose(env.targets[:, 2:], before[:, 2:], atol=1e-12)
    # the history's newest frame holds the tracking error (target - position) and the action
    frame = env.get_observations()["history"][:, -1]
    joint_pos = env.sensordata[:, env.sensors.columns([f"jointpos:{j}" for j in hand_mod.JOINT_NAMES])]
    np.testing.assert_allclose(frame[:, :51], (env.targets - joint_pos.double()).float(), atol=1e-5)
    np.testing.assert_allclose(frame[:, 51:], action.clamp(-1, 1))


def test_relative_actions_never_wind_up():
    """Pushing for 40 steps (a = 0.25 on the wrist, fingers squeezing at 1) keeps every PD target
    near its joint (one step's 0.05, plus what contact pushed the joint back within the step): the
    integrating mode
    (target = last target + 0.05 a) builds up half a metre on the blocked slide in the same steps."""
    cfg = with_sim(articulated_env_cfg(object="drawer_wide"), num_envs=2, num_threads=1)
    errors = {}
    for mode in ("relative", "delta"):
        env = ContactEnv(replace(cfg, actions=replace(cfg.actions, mode=mode)))
        action = torch.zeros(2, 51)
        action[:, :6] = 0.25
        action[:, 6:] = 1.0
        action[1, :6] = -0.25
        for _ in range(40):
            env.step(action)
        cols = env.sensors.columns([f"jointpos:{j}" for j in hand_mod.JOINT_NAMES])
        errors[mode] = (env.targets - env.sensordata[:, cols].double()).abs().amax().item()
        env.close()
    assert errors["relative"] <= 0.08, errors
    assert errors["delta"] > 0.3, errors


def test_success_and_detachment_on_hand_built_states(env):
    info = object_spec(DEFAULT_OBJECTS["drawer_wide"])[1]
    joint, handle = OBJECT_PREFIX + info.joint, OBJECT_PREFIX + info.handle_site
    part_adr = int(env.model.jnt_qposadr[env.model.joint(joint).id])
    tx_adr = int(env.model.jnt_qposadr[env.model.joint("right_wrist_tx").id])
    success_demo = task_mdp.OpeningReached(env, joint, success_threshold(info, "demo"))
    success_range = task_mdp.OpeningReached(env, joint, success_threshold(info, "range"))
    assert success_threshold(info, "demo") == pytest.approx(0.5 * info.demo_opening)
    assert success_threshold(info, "range") == pytest.approx(0.5 * info.range[1])
    detached = task_mdp.Detached(env, hand_mod.PALM_SITE, handle, threshold=0.10)
    qpos = env.default_qpos.repeat(4, 1)
    # world 0: opened to 0.55 of the demo (success by the demo, not by half the range: 0.25 < 0.252)
    # world 1: opened to 0.45 of the demo; worlds 2, 3: closed
    qpos[0, part_adr] = 0.55 * info.demo_opening
    qpos[1, part_adr] = 0.45 * info.demo_opening
    qpos[3, tx_adr] = 0.3  # world 3 starts 0.3 m from its grasp: never near the handle
    _set_state(env, qpos)
    assert success_demo(env).tolist() == [True, False, False, False]
    assert success_range(env).tolist() == [False, False, False, False]
    assert detached(env).tolist() == [False, False, False, False]
    # the hand moves; world 2 leaves the handle after having held it, world 3 was never near
    qpos[2, tx_adr] = 0.3
    _set_state(env, qpos)
    assert detached(env).tolist() == [False, False, True, False]
    detached.reset(torch.tensor([2]))
    assert detached(env).tolist() == [False, False, False, False]


def test_reward_terms_by_hand(env):
    info = object_spec(DEFAULT_OBJECTS["drawer_wide"])[1]
    joint, handle = OBJECT_PREFIX + info.joint, OBJECT_PREFIX + info.handle_site
    part_adr = int(env.model.jnt_qposadr[env.model.joint(joint).id])
    qpos = env.default_qpos.repeat(4, 1)
    qpos[:, part_adr] = 0.0  # (the grasp's closing fingers nudge the held part by about 1e-4)
    _set_state(env, qpos)
    approach = task_mdp.HandleApproach(env, hand_mod.PALM_SITE, handle)
    palm = env.sensordata[:, env.sensors.slice(f"framepos:{hand_mod.PALM_SITE}")]
    site = env.sensordata[:, env.sensors.slice(f"framepos:{handle}")]
    d = torch.linalg.vector_norm(site - palm, dim=1)
    torch.testing.assert_close(approach(env), -0.25 * d + 0.10 * torch.exp(-5 * d))
    progress = task_mdp.OpeningProgress(env, joint, opening=0.4)
    assert progress(env).abs().max() == 0.0  # first call measures from here
    qpos[:, part_adr] = torch.tensor([0.1, 0.0, 0.2, 0.04], dtype=torch.float64)
    _set_state(env, qpos)
    torch.testing.assert_close(progress(env), torch.tensor([0.25, 0.0, 0.5, 0.1]))


def test_damping_randomized_and_fixed():
    cfg = with_sim(articulated_env_cfg(object="door_left"), num_envs=8, num_threads=1)
    env = ContactEnv(cfg)
    dof = int(env.model.jnt_dofadr[env.model.joint(OBJECT_PREFIX + "part_joint").id])
    damping = env.sim.get_param(WorldParam.JOINT_DAMPING)[:, dof]
    assert bool(((damping >= NOMINAL_DAMPING) & (damping <= 2 * NOMINAL_DAMPING)).all()) and damping.std() > 0
    critic = env.get_observations()["critic"]
    torch.testing.assert_close(critic[:, 118], (damping / NOMINAL_DAMPING).float())
    env.close()
    env = ContactEnv(with_fixed_damping(cfg, 4.0))
    assert env.sim.get_param(WorldParam.JOINT_DAMPING)[:, dof].tolist() == [4 * NOMINAL_DAMPING] * 8
    env.close()


def test_bad_object_names_fail_clearly():
    with pytest.raises(ConfigError, match="drawer_wide"):
        articulated_env_cfg(object="drawr_wide")
    with pytest.raises(ConfigError, match="success definition"):
        articulated_env_cfg(object="drawer_wide", success="half")
    assert math.isclose(DEFAULT_OBJECTS["door_left"].demo_opening, math.radians(60))


def test_demo_export_round_trips(tmp_path):
    from contactmimic.cli import main
    from contactmimic.tasks.articulated.demo import DemoTrajectory

    assert main(["demo", "export", "--out", str(tmp_path), "--objects", "door_left", "drawer_tall"]) == 0
    index = json.loads((tmp_path / "index.json").read_text())
    assert [d["object"] for d in index["demos"]] == ["door_left", "drawer_tall"]
    assert index["joints"] == list(hand_mod.JOINT_NAMES)
    demo = DemoTrajectory.load(tmp_path / "door_left.npz")
    assert demo.hand_qpos.shape == (index["demos"][0]["frames"], 51)
    assert demo.handle_quat.shape == (len(demo.part_q), 4)
    np.testing.assert_allclose(np.linalg.norm(demo.handle_quat, axis=1), 1.0, atol=1e-9)
    assert demo.part_q[0] == 0.0 and demo.part_q[-1] == pytest.approx(math.radians(60))
    # the part turns about a fixed hinge, so the handle stays at a fixed distance from it
    hinge_xy = np.array([-0.02, 0.225])  # door_left: hinge at x = -WALL, y = +width / 2
    radius = np.linalg.norm(demo.handle_pos[:, :2] - hinge_xy, axis=1)
    np.testing.assert_allclose(radius, radius[0], atol=1e-9)


def test_open_all_splits_worlds_over_the_seven_objects():
    from contactmimic.envs.mixed import make_env
    from contactmimic.registry import make_env_cfg

    env = make_env(make_env_cfg("open-all", num_envs=9, num_threads=1))
    assert env.sizes == [2, 2, 1, 1, 1, 1, 1] and env.num_envs == 9
    assert env.object_index.tolist() == [0, 0, 1, 1, 2, 3, 4, 5, 6]
    obs, rewards, dones, extras = env.step(torch.zeros(9, 51))
    assert tuple(obs["history"].shape) == (9, 16, 102) and rewards.shape == (9,) and dones.shape == (9,)
    assert extras["time_outs"].shape == (9,)
    env.episode_length_buf = torch.arange(9)
    assert env.envs[1].episode_length_buf.tolist() == [2, 3]
    env.close()
    with pytest.raises(ConfigError, match="at least the number of scenes"):
        make_env_cfg("open-all", num_envs=3)
