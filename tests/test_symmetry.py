"""The G1 tracking task's left-right mirror (``tasks/humanoid/symmetry.py``) and PPO's symmetry augmentation.

The decisive check is physical: a world set to the mirror of another world's robot state (root position
and orientation reflected, joints swapped and signed by the mirror's table) must observe the mirror of
what the first observes, term by term, through the env's own sensors and frames."""

from __future__ import annotations

import dataclasses
import json

import mujoco
import pytest
import torch

from contactmimic.assets.g1.robot import action_scale, joint_order, knees_bent_ctrl
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.envs.symmetry import MirrorCfg, SignedPermutation
from contactmimic.errors import ConfigError
from contactmimic.rl.symmetry import augment
from contactmimic.tasks.humanoid.config import sit_env_cfg
from contactmimic.tasks.humanoid.symmetry import joint_mirror, mirror_name

ROBOT_TERMS = ("base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel", "body_pose")
"""The critic's terms that read the robot alone (the others read the reference or the props, which the
mirrored world does not mirror)."""


@pytest.fixture(scope="module")
def env():
    env = ContactEnv(with_sim(sit_env_cfg(seed=3), num_envs=2, num_threads=1))
    yield env
    env.close()


def test_signed_permutation_by_hand():
    p = SignedPermutation((2, 0, 1), (1.0, -1.0, 1.0))
    x = torch.tensor([[10.0, 20.0, 30.0]])
    assert p.apply(x).tolist() == [[30.0, -10.0, 20.0]]
    both = SignedPermutation.concat([p, SignedPermutation.signs((-1,))])
    assert both.apply(torch.tensor([[10.0, 20.0, 30.0, 5.0]])).tolist() == [[30.0, -10.0, 20.0, -5.0]]
    swapped = SignedPermutation.signs((1, -1)).blocks([1, 0])  # two 2-D blocks that trade places
    assert swapped.apply(torch.tensor([[1.0, 2.0, 3.0, 4.0]])).tolist() == [[3.0, -4.0, 1.0, -2.0]]
    for bad in (((0, 0), (1.0, 1.0)), ((0, 1), (1.0,)), ((0, 1), (1.0, 0.5))):
        with pytest.raises(ConfigError):
            SignedPermutation(*bad)
    with pytest.raises(ConfigError, match="covers 3 columns"):
        p.apply(torch.zeros(1, 4))


def test_joint_table_by_hand():
    joints = joint_order()
    m = joint_mirror(joints)
    i = joints.index
    assert m.index[i("left_hip_roll_joint")] == i("right_hip_roll_joint") and m.sign[i("left_hip_roll_joint")] == -1
    assert m.index[i("right_knee_joint")] == i("left_knee_joint") and m.sign[i("right_knee_joint")] == 1
    assert m.index[i("waist_yaw_joint")] == i("waist_yaw_joint") and m.sign[i("waist_yaw_joint")] == -1
    assert m.index[i("waist_pitch_joint")] == i("waist_pitch_joint") and m.sign[i("waist_pitch_joint")] == 1
    assert mirror_name("left_wrist") == "right_wrist" and mirror_name("torso") == "torso"
    # the default pose and the action scales are their own mirrors, so offset actions mirror by the table
    default = torch.as_tensor(knees_bent_ctrl(), dtype=torch.float64)[None]
    torch.testing.assert_close(m.apply(default), default)
    scale = torch.tensor(action_scale(joints))[None]
    torch.testing.assert_close(m.apply(scale).abs(), scale)
    x = torch.randn(4, len(joints))
    torch.testing.assert_close(m.apply(m.apply(x)), x)  # an involution


def _mirrored_state(env, qpos, qvel):
    """World 0's robot state reflected through its sagittal plane (y -> -y), the props left as they are."""
    model = env.model
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    qpos, qvel = qpos.clone(), qvel.clone()
    q0, v0 = qpos.clone(), qvel.clone()
    root = names.index("floating_base_joint") if "floating_base_joint" in names else 0
    pa, va = int(model.jnt_qposadr[root]), int(model.jnt_dofadr[root])
    qpos[pa + 1] = -q0[pa + 1]  # position (x, -y, z)
    qpos[pa + 4], qpos[pa + 6] = -q0[pa + 4], -q0[pa + 6]  # quaternion (w, -x, y, -z): R -> M R M
    qvel[va + 1] = -v0[va + 1]  # world linear velocity (x, -y, z)
    qvel[va + 3], qvel[va + 5] = -v0[va + 3], -v0[va + 5]  # body angular velocity, a pseudovector (-x, y, -z)
    joints = joint_order()
    table = joint_mirror(joints)
    for k, name in enumerate(joints):
        src = names.index(joints[table.index[k]])
        dst = names.index(name)
        qpos[model.jnt_qposadr[dst]] = table.sign[k] * q0[model.jnt_qposadr[src]]
        qvel[model.jnt_dofadr[dst]] = table.sign[k] * v0[model.jnt_dofadr[src]]
    return qpos, qvel


def test_a_mirrored_robot_observes_the_mirror(env):
    gen = torch.Generator().manual_seed(4)
    for _ in range(6):  # a random, moving, tilted state
        env.step(torch.rand(env.num_envs, env.num_actions, generator=gen) * 2 - 1)
    qpos, qvel = env.sim.qpos.clone(), env.sim.qvel.clone()
    qpos[1], qvel[1] = _mirrored_state(env, qpos[0], qvel[0])
    env.sim.reset(torch.arange(2), qpos=qpos, qvel=qvel, ctrl=env.sim.ctrl.clone())
    env.sync_sensors()
    obs = env.refresh_observations()
    layout = env.observation_manager.layout["critic"]
    mirrored = env.mirror.observations("critic", obs["critic"])
    start = 0
    checked = []
    for name, width in layout:
        cols = slice(start, start + width)
        start += width
        if name not in ROBOT_TERMS:
            continue
        checked.append(name)
        assert float(obs["critic"][0, cols].abs().max()) > 1e-3  # a term that tests something
        torch.testing.assert_close(mirrored[0, cols], obs["critic"][1, cols], atol=2e-3, rtol=1e-3, msg=name)
    assert set(checked) == set(ROBOT_TERMS)


def test_augment_doubles_and_mirrors_every_group(env):
    obs = env.refresh_observations()
    actions = torch.randn(2, env.num_actions)
    aug_obs, aug_actions = augment(env=env, obs=obs, actions=actions)
    assert aug_obs.batch_size[0] == 4 and aug_actions.shape == (4, env.num_actions)
    for group in obs.keys():  # noqa: SIM118 (a TensorDict)
        torch.testing.assert_close(aug_obs[group][:2], obs[group])
        torch.testing.assert_close(env.mirror.observations(group, aug_obs[group][2:]), obs[group])  # involution
    torch.testing.assert_close(aug_actions[2:], env.mirror.actions.apply(actions))
    assert augment(env=env, obs=None, actions=actions)[0] is None


def test_missing_mirrors_are_named():
    cfg = with_sim(sit_env_cfg(seed=0), num_envs=1, num_threads=1)
    plain = ContactEnv(dataclasses.replace(cfg, mirror=None))
    with pytest.raises(ConfigError, match="declares no mirror"):
        _ = plain.mirror
    plain.close()
    terms = {k: v for k, v in cfg.mirror.terms.items() if k != "joint_vel"}
    partial = MirrorCfg(actions=cfg.mirror.actions, terms=terms)
    env = ContactEnv(dataclasses.replace(cfg, mirror=partial))
    with pytest.raises(ConfigError, match="'joint_vel' of group 'actor' has no mirror"):
        _ = env.mirror
    env.close()


def test_a_training_with_symmetry_runs_and_logs_the_mirror_loss(tmp_path):
    """Two PPO iterations of the sit-chair task with the augmentation on: rsl_rl trains on the doubled
    minibatches and logs the policy's disagreement with its own mirror."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from contactmimic.registry import get_task
    from contactmimic.runs.train import train

    cfg = dataclasses.replace(get_task("sit-chair").recipe(), iterations=2, num_steps_per_env=8, symmetry=True)
    run = train("sit-chair", cfg, num_envs=4, num_threads=1, runs_root=tmp_path)
    acc = EventAccumulator(str(run), size_guidance={"scalars": 0})
    acc.Reload()
    losses = [e.value for e in acc.Scalars("Loss/symmetry")]
    assert len(losses) == 2 and all(v >= 0 and v == v for v in losses)
    assert json.loads((run / "config.json").read_text())["train_cfg"]["symmetry"] is True


def test_the_mirror_loss_needs_the_augmentation():
    from contactmimic.rl.configs import TrainCfg, runner_cfg

    with pytest.raises(ConfigError, match="mirror_loss needs symmetry"):
        TrainCfg(mirror_loss=10.0)
    with pytest.raises(ConfigError, match="mirror_loss must be >= 0"):
        TrainCfg(symmetry=True, mirror_loss=-1.0)
    cfg = runner_cfg(TrainCfg(method="state_only", symmetry=True, mirror_loss=10.0))["algorithm"]["symmetry_cfg"]
    assert cfg["use_data_augmentation"] and cfg["use_mirror_loss"] and cfg["mirror_loss_coeff"] == 10.0
    assert "symmetry_cfg" not in runner_cfg(TrainCfg(method="state_only"))["algorithm"]


def test_the_shared_pass_mirror_loss_equals_rsl_rls_second_pass():
    """``SharedPassSymmetry`` reads the mirror loss's action means from PPO's own actor pass on the doubled
    minibatch: its loss and the actor's gradients equal those of rsl_rl's second pass (to rounding), on
    observations the sit-chair env produced, and the runner uses it."""
    from types import SimpleNamespace

    from rsl_rl.extensions import Symmetry

    from contactmimic.registry import get_task
    from contactmimic.rl.symmetry import SharedPassSymmetry
    from contactmimic.runs.train import build

    cfg = dataclasses.replace(get_task("sit-chair").recipe(), symmetry=True, mirror_loss=10.0)
    env, runner = build("sit-chair", cfg, num_envs=4, num_threads=1)
    try:
        assert type(runner.alg.symmetry) is SharedPassSymmetry and runner.alg.symmetry.mirror_loss_coeff == 10.0
        actor = runner.alg.actor
        torch.manual_seed(0)
        rows = [env.get_observations()]
        for _ in range(3):
            rows.append(env.step(torch.randn(4, env.num_actions))[0])
        obs = torch.cat(rows, dim=0)  # 16 transitions
        with torch.no_grad():  # weights away from their init, so the mirror gap is not near zero by construction
            for p in actor.parameters():
                p.add_(0.05 * torch.randn_like(p))
        batch = SimpleNamespace(observations=augment(env, obs=obs)[0])
        reference = Symmetry(env, augment, use_data_augmentation=True, use_mirror_loss=True, mirror_loss_coeff=10.0)

        def loss_and_grads(sym):
            actor.zero_grad()
            actor(batch.observations, stochastic_output=True)  # PPO's pass over the doubled minibatch
            loss = sym.compute_loss(actor, batch, 16)
            loss.backward()
            return loss.detach(), [p.grad.clone() for p in actor.parameters() if p.grad is not None]

        shared_loss, shared_grads = loss_and_grads(runner.alg.symmetry)
        ref_loss, ref_grads = loss_and_grads(reference)
        assert ref_loss > 1e-6 and torch.allclose(shared_loss, ref_loss, rtol=1e-6, atol=0)
        assert len(shared_grads) == len(ref_grads) > 0
        for a, b in zip(shared_grads, ref_grads, strict=True):
            assert torch.allclose(a, b, rtol=1e-4, atol=1e-7)
        # a pass over another batch is not taken for this one's: the second pass runs instead
        actor(obs, stochastic_output=True)
        assert torch.allclose(runner.alg.symmetry.compute_loss(actor, batch, 16), ref_loss, rtol=1e-6)
    finally:
        env.close()
