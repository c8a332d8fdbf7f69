"""The CONTACTMimic tracking task on the built-in sitting clip: reference-state starts track
perfectly, clocks and contact commands follow the clip, terminations fire on large errors."""

from __future__ import annotations

import pytest
import torch

from contactmimic import quat
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg
from contactmimic.tasks.humanoid import mdp as hmdp
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.config import sit_env_cfg
from contactmimic.tasks.humanoid.tracking import tracking_state


@pytest.fixture(scope="module")
def env():
    from dataclasses import replace

    cfg = with_sim(sit_env_cfg(augment=False), num_envs=3, num_threads=1)
    motion = replace(
        cfg.commands["motion"],
        params=dict(cfg.commands["motion"].params)
        | {"pose_noise": (0.0,) * 6, "velocity_noise": (0.0,) * 6, "joint_noise": 0.0},
    )
    env = ContactEnv(replace(cfg, commands={"motion": motion}))
    yield env
    env.close()


def test_observations_and_contact_command(env):
    obs = env.get_observations()
    # reference joints, anchor position and orientation errors, base linear and angular velocity,
    # projected gravity, joint positions and velocities, last action, contact command
    assert tuple(obs["actor"].shape) == (3, 58 + 3 + 6 + 3 + 3 + 3 + 58 + 29 + 36)
    assert tuple(obs["critic"].shape) == (3, 199 + 14 * 9 + 36)  # + body poses in the anchor frame, true labels
    labels = motion_command(env).state.labels[motion_command(env).state.time]
    assert torch.equal(env.commands["contact"], labels)


def test_reference_state_start_tracks_the_reference(env):
    env.reset()
    for kind in ("anchor_pos", "anchor_ori", "body_pos", "body_ori"):
        err = hmdp.TrackingReward(env, kind, 0.3).error(env)
        assert err.abs().max() < 1e-6, kind  # posed exactly at the reference
    # posed at the reference, a commanded body's contact point is its reference gap from the part's
    # (labels stay on up to the 2 cm off-distance), so r_cd's pull is nearly 1
    commanded = env.commands["contact"]
    assert commanded.any()
    to_reference = tracking_state(env).contact_point_distance
    assert to_reference[commanded].max() < 0.02
    with_contact = commanded.flatten(1).any(dim=1)
    assert hmdp.ContactDistanceReward(env)(env)[with_contact].min() > 0.99
    vel = hmdp.TrackingReward(env, "body_lin_vel", 1.0).error(env)
    assert vel.max() < 1e-3  # velocities from the clip's finite differences
    m, t = motion_command(env).state, motion_command(env).state.time
    expected = quat.rotate_inverse(m.root_quat[t], m.root_lin_vel[t])  # the critic's base velocity, body frame
    torch.testing.assert_close(hmdp.root_lin_vel_b(env), expected, atol=1e-4, rtol=1e-4)
    assert not hmdp.AnchorTermination(env)(env).any() and not hmdp.EndEffectorTermination(env)(env).any()


def test_clock_advances_and_terminations_fire(env):
    env.reset()
    t0 = motion_command(env).state.time.clone()
    env.step(torch.zeros(3, 29))
    assert torch.equal(motion_command(env).state.time, (t0 + 1).clamp(max=motion_command(env).state.num_frames - 1))
    assert torch.equal(env.commands["contact"], motion_command(env).state.labels[motion_command(env).state.time])
    ids = torch.arange(3)
    qpos = env.sim.qpos.clone()
    qpos[:, 2] -= 0.3  # the whole robot 0.3 m below its reference
    env.sim.reset(ids, qpos=qpos, qvel=torch.zeros_like(env.sim.qvel), ctrl=env.sim.ctrl.clone())
    env.sync_sensors()
    assert hmdp.AnchorTermination(env, height=0.25)(env).all()
    assert hmdp.EndEffectorTermination(env, height=0.25)(env).all()
    motion_command(env).set_time(motion_command(env).state.num_frames - 1)
    assert hmdp.motion_ended(env).all()


def test_keypoint_only_baseline_drops_the_contact_terms():
    cfg = make_env_cfg("sit-chair", num_envs=2, contact=False)
    assert "contact_match" not in cfg.rewards and "contact_command" not in cfg.observations["actor"].terms


def test_undesired_contacts_count_links_off_the_command(env):
    term = hmdp.UndesiredContacts(env)
    from contactmimic.assets.g1.robot import home_qpos
    from contactmimic.motion.library.sitting import sitting_clip

    stand = torch.as_tensor(home_qpos(env.model))
    stand[0] = float(sitting_clip().root_pos[0, 0])  # the clip's first frame: in front of the chair, only feet touch
    qpos = stand.repeat(3, 1)
    ids = torch.arange(3)
    env.sim.reset(ids, qpos=qpos, qvel=torch.zeros_like(env.sim.qvel), ctrl=env.sim.ctrl.clone())
    env.sync_sensors()
    env.commands["contact"][:] = False
    assert term(env).tolist() == [0.0, 0.0, 0.0]
    # sunk 0.55 m into the floor: both shins (knee links) touch it, wanted by no command
    qpos[1, 2] -= 0.55
    env.sim.reset(ids, qpos=qpos, qvel=torch.zeros_like(env.sim.qvel), ctrl=env.sim.ctrl.clone())
    env.sync_sensors()
    counts = term(env)
    assert counts.tolist() == [0.0, 2.0, 0.0]
    assert term.torch_count(env).tolist() == counts.tolist()  # the compiled pass against the torch formulas
    # commanding every body to touch makes those same contacts wanted
    env.commands["contact"][:] = True
    assert term(env).tolist() == term.torch_count(env).tolist() == [0.0, 0.0, 0.0]
    # one body commanded: only the links that body owns are excused, in the compiled pass as in torch
    env.commands["contact"][:] = False
    env.commands["contact"][1, 0, 0] = True
    assert term(env).tolist() == term.torch_count(env).tolist()


def test_undesired_contacts_weight_reaches_the_reward():
    assert make_env_cfg("sit-chair", num_envs=2).rewards["undesired_contacts"].weight == -0.1  # mjlab's
    cfg = make_env_cfg("sit-chair", num_envs=2, undesired_contacts_weight=-1.0)
    assert cfg.rewards["undesired_contacts"].weight == -1.0


def test_start_sampler_state_survives_a_checkpoint(env, tmp_path):
    """A resumed training continues the adaptive sampler's failure estimate instead of restarting
    it from uniform (it takes ~1/alpha = 1000 steps to rebuild)."""
    from contactmimic.rl.configs import TrainCfg, runner_cfg
    from contactmimic.rl.runner import ContactRunner, obs_groups_of

    sampler = motion_command(env).sampler
    saved = sampler.failures.clone()
    try:
        runner = ContactRunner(env, runner_cfg(TrainCfg(method="state_only"), obs_groups=obs_groups_of(env)))
        sampler.failures[:] = torch.arange(len(sampler.failures), dtype=torch.float64)
        runner.save(str(tmp_path / "model_0.pt"))
        sampler.failures.zero_()
        runner.load(str(tmp_path / "model_0.pt"))
        assert torch.equal(sampler.failures, torch.arange(len(sampler.failures), dtype=torch.float64))
        with pytest.raises(ConfigError, match="bins"):  # a checkpoint of another clip
            sampler.load_state_dict({"failures": torch.zeros(len(sampler.failures) + 1)})
    finally:
        sampler.failures.copy_(saved)


def test_undesired_contacts_needs_its_sensors(env):
    with pytest.raises(ConfigError, match="link contact sensors"):
        hmdp.UndesiredContacts(env, links=["left_ankle_roll_link"])


def test_domain_randomization_and_pushes(env):
    from contactmimic.sim.backend import WorldParam

    model = env.model
    floor = model.geom("floor").id
    friction = env.sim.get_param(WorldParam.GEOM_FRICTION)[:, floor, 0]
    assert bool(((friction >= 0.3) & (friction <= 1.6)).all()) and len(set(friction.tolist())) == 3
    pelvis = model.body("pelvis").id
    mass = env.sim.get_param(WorldParam.BODY_MASS)[:, pelvis] / model.body_mass[pelvis]
    assert bool(((mass >= 0.9) & (mass <= 1.1)).all()) and len(set(mass.tolist())) == 3
    knee = model.jnt_dofadr[model.joint("left_knee_joint").id]
    loss = env.sim.get_param(WorldParam.JOINT_FRICTIONLOSS)[:, knee]
    assert bool(((loss >= 0.0) & (loss <= 0.3)).all()) and float(model.dof_frictionloss[knee]) == 0.0
    # each world's next push is 1-3 s away, and a push changes the root velocity, not the pose
    left = env.event_manager._time_left["push"]
    assert bool(((left > 0) & (left <= 3.0)).all())
    push = next(t for n, t, _ in env.event_manager._by_mode["interval"] if n == "push")
    env.reset()
    qpos, qvel = env.sim.qpos.clone(), env.sim.qvel.clone()
    push(env, torch.tensor([1]))
    dv = env.sim.qvel - qvel
    assert torch.equal(env.sim.qpos, qpos) and dv[[0, 2]].abs().max() == 0
    assert dv[1, :6].abs().max() > 0 and bool((dv[1, :3].abs() <= torch.tensor([0.5, 0.5, 0.2]) + 1e-9).all())


def test_without_randomization_the_model_is_nominal():
    cfg = with_sim(sit_env_cfg(randomize=False, augment=False), num_envs=2, num_threads=1)
    assert not {"link_masses", "push"} & set(cfg.events)


def test_actions_scale_per_joint_around_the_knees_bent_pose(env):
    """mjlab's scale by hand: 0.25 x effort / stiffness, e.g. hip pitch 0.25 x 88 / 40.179 = 0.548."""
    from contactmimic.assets.g1.robot import KNEES_BENT, joint_order

    order = joint_order()
    scale = dict(zip(order, env.action_scale.tolist(), strict=True))
    assert scale["left_hip_pitch_joint"] == pytest.approx(0.25 * 88.0 / 40.17923864, abs=1e-6)
    assert scale["right_knee_joint"] == pytest.approx(0.25 * 139.0 / 99.09842778, abs=1e-6)
    assert scale["left_ankle_pitch_joint"] == pytest.approx(0.25 * 50.0 / 28.5012462, abs=1e-6)
    assert scale["left_wrist_yaw_joint"] == pytest.approx(0.25 * 5.0 / 16.77832748, abs=1e-6)
    default = dict(zip(order, env.default_ctrl[env.actuator_ids].tolist(), strict=True))
    assert default["left_knee_joint"] == pytest.approx(KNEES_BENT["left_knee_joint"]) == 0.669
    env.reset()
    action = torch.zeros(3, 29)
    action[:, order.index("left_knee_joint")] = 1.0
    env.step(action)
    knee = env.targets[0, order.index("left_knee_joint")].item()
    assert knee == pytest.approx(0.669 + scale["left_knee_joint"])


def test_imu_observations_and_actor_noise(env):
    """Posed exactly at the reference start (the fixture has no start noise): gravity in the pelvis
    frame is the reference pelvis's R^T (0, 0, -1); the actor's copy carries its noise."""
    from contactmimic import quat
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

    env.reset()
    gravity = hmdp.projected_gravity_b(env)
    m = motion_command(env).state
    pelvis_q = m.body_quat[m.time, TRACKED_BODIES.index("pelvis")]
    expected = quat.rotate_inverse(pelvis_q, torch.tensor([0.0, 0.0, -1.0]).expand(3, 3))
    torch.testing.assert_close(gravity, expected, atol=1e-4, rtol=1e-4)
    obs = env.observation_manager.compute()
    layout = dict(env.observation_manager.layout["actor"])
    start = sum(w for name, w in env.observation_manager.layout["actor"][: list(layout).index("projected_gravity")])
    actor_gravity = obs["actor"][:, start : start + 3]
    noise = (actor_gravity - gravity).abs()
    assert 0 < noise.max() <= 0.05 + 1e-6  # mjlab's +-0.05 on the projected gravity
    # every actor term against the critic's clean copy: noised within its own width, the rest exact
    from contactmimic.tasks.humanoid.config import ACTOR_NOISE

    def columns(group):
        out, start = {}, 0
        for name, width in env.observation_manager.layout[group]:
            out[name] = obs[group][:, start : start + width]
            start += width
        return out

    actor, critic = columns("actor"), columns("critic")
    for name, value in actor.items():
        difference = (value - critic[name]).abs()
        if name in ACTOR_NOISE:
            assert 0 < difference.max() <= ACTOR_NOISE[name] * (1 + 1e-5) + 1e-6, name
        else:
            assert difference.max() == 0, name


def test_labels_reach_the_command_by_name_not_by_position():
    """A clip with its contact bodies and parts stored in another order commands the same contacts;
    a clip whose names are not the scene's is refused, naming both."""
    from dataclasses import replace

    import numpy as np

    from contactmimic.motion.library.sitting import sitting_clip

    clip = sitting_clip()
    b = np.random.default_rng(0).permutation(len(clip.contact_body_names))
    p = np.array([2, 0, 1])
    permuted = clip.with_(
        contact_body_names=tuple(clip.contact_body_names[i] for i in b),
        part_names=tuple(clip.part_names[i] for i in p),
        contact_labels=clip.contact_labels[:, b][:, :, p],
        contact_points_w=clip.contact_points_w[:, b][:, :, p],
        contact_points_b=clip.contact_points_b[:, b][:, :, p],
        contact_frame_links=tuple(clip.contact_frame_links[i] for i in b),
    )
    assert not np.array_equal(permuted.contact_labels, clip.contact_labels)
    commands = []
    for source in (clip, permuted):
        cfg = with_sim(sit_env_cfg(augment=False, randomize=False), num_envs=2, num_threads=1)
        motion = replace(cfg.commands["motion"], params=dict(cfg.commands["motion"].params) | {"clip": source})
        env = ContactEnv(replace(cfg, commands={"motion": motion}))
        motion_command(env).set_time(torch.tensor([150, 150]))
        commands.append(env.commands["contact"].clone())
        env.close()
    assert torch.equal(commands[0], commands[1]) and commands[0].any()
    with pytest.raises(ConfigError, match=r"contact parts .* are not the scene's"):
        clip.contacts_as(tuple(clip.contact_body_names), ("seat", "backrest", "arm"))


def test_compiled_clock_and_contact_command_match_the_torch_formulas():
    """``tasks.humanoid.clock`` against the motion command's torch path, on worlds with random
    frames, clips (a paired clip's segment), flips, masks and worlds standing still."""
    env = ContactEnv(make_env_cfg("motion-wipe_whiteboard", num_envs=16, num_threads=1))
    try:
        command, m = motion_command(env), motion_command(env).state
        assert m.num_segments == 2  # the original and the inflated clip, stacked
        g = torch.Generator().manual_seed(0)
        m.offset[:] = torch.randint(0, m.num_segments, (16,), generator=g) * m.num_frames
        m.label_offset[:] = torch.randint(0, m.num_segments, (16,), generator=g) * m.num_frames
        m.time[:] = m.offset + torch.randint(0, m.num_frames, (16,), generator=g)
        m.time[:3] = m.offset[:3] + m.num_frames - 1  # at the clip's last frame: they stay there
        m.stand_still[:] = torch.rand(16, generator=g) < 0.3
        m.flip[:] = torch.rand(m.flip.shape, generator=g) < 0.2
        m.off[:] = torch.rand(m.off.shape, generator=g) < 0.2
        start = m.time.clone()
        results = {}
        for compiled in (True, False):
            m.time[:] = start
            command._compiled = compiled
            for _ in range(3):
                command.step(env.step_dt)
            results[compiled] = (m.time.clone(), env.commands["contact"].clone())
        assert torch.equal(results[True][0], results[False][0])
        assert torch.equal(results[True][1], results[False][1])
        moved = ~m.stand_still
        assert torch.equal(
            results[True][0][moved & (start < m.offset + m.num_frames - 3)],
            (start + 3)[moved & (start < m.offset + m.num_frames - 3)],
        )
        assert torch.equal(results[True][0][m.stand_still], start[m.stand_still])
    finally:
        env.close()
