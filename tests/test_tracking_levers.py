"""The tracking recipe's levers: actions as corrections to the reference (zero action gives the
reference's joint targets, in the env and in the deploy runner), the learned std's bound, and the
failure-focused start sampler's distribution, each worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.config import tracking_env_cfg
from contactmimic.tasks.humanoid.sampling import AdaptiveCfg, AdaptiveSampler


def _env(**overrides) -> ContactEnv:
    cfg = tracking_env_cfg(
        sitting_clip, randomize=False, augment=False, observation_noise=False, command_noise=0.0, **overrides
    )
    return ContactEnv(with_sim(cfg, num_envs=2, num_threads=1))


def test_zero_action_in_reference_mode_targets_the_reference_joints():
    env = _env(action_mode="reference")
    clip = sitting_clip()
    cols = clip.joint_index(
        [env.model.joint(int(env.model.actuator_trnid[i, 0])).name for i in env.actuator_ids.tolist()]
    )
    low, high = env._ctrl_low, env._ctrl_high  # the targets are clipped to the actuators' ranges
    for scale in (0.0, 0.1):
        frames = motion_command(env).state.time.clone()  # each world's clock, where its episode started
        expected = torch.as_tensor(clip.joint_pos[frames.numpy()][:, cols], dtype=torch.float64)
        torch.testing.assert_close(env.target_base(), expected, atol=1e-6, rtol=0)
        _, _, dones, _ = env.step(torch.full((2, env.num_actions), scale))
        kept = ~dones  # a world that reset starts its new episode's targets at the reset state
        assert bool(kept.any())
        target = torch.maximum(torch.minimum(expected + scale * env.action_scale, high), low)
        torch.testing.assert_close(env.targets[kept], target[kept], atol=1e-6, rtol=0)
    env.close()


def test_offset_mode_stays_around_the_knees_bent_pose():
    env = _env()
    default = env.default_ctrl[env.actuator_ids].expand(2, -1)
    torch.testing.assert_close(env.target_base(), default)
    _, _, dones, _ = env.step(torch.zeros(2, env.num_actions))
    torch.testing.assert_close(env.targets[~dones], default[~dones])
    env.close()


def test_bad_action_mode_is_refused():
    with pytest.raises(ConfigError, match="action_mode must be 'offset' or 'reference'"):
        tracking_env_cfg(sitting_clip, action_mode="residual")


def test_deploy_runner_adds_the_action_to_the_reference_at_its_clock():
    from contactmimic.deploy.sim2sim import Sim2Sim
    from contactmimic.runs.export import env_metadata

    env = _env(action_mode="reference", state_estimation=False)
    meta = env_metadata(env, ["actor"]) | {"history_group": None}
    env.close()
    assert meta["action_mode"] == "reference"
    clip = sitting_clip()
    runner = Sim2Sim(meta, clip)
    runner.reset(frame=60)
    runner.act(np.zeros(len(meta["joint_names"])))
    cols = clip.joint_index(meta["joint_names"])
    np.testing.assert_allclose(runner.targets, np.clip(clip.joint_pos[60, cols], runner.ctrl_low, runner.ctrl_high))
    offset = Sim2Sim(meta | {"action_mode": "offset"}, clip)
    offset.reset(frame=60)
    offset.act(np.zeros(len(meta["joint_names"])))
    np.testing.assert_allclose(offset.targets, np.clip(offset.default, offset.ctrl_low, offset.ctrl_high))


def test_learned_std_is_bounded():
    from rsl_rl.modules.distribution import GaussianDistribution

    from contactmimic.rl.configs import TrainCfg, runner_cfg

    cfg = TrainCfg(method="state_only", fixed_std=None, init_std=0.3, max_std=0.5)
    dist_cfg = runner_cfg(cfg)["actor"]["distribution_cfg"]
    assert dist_cfg["std_range"] == (1e-6, 0.5)
    dist = GaussianDistribution(3, **{k: v for k, v in dist_cfg.items() if k != "class_name"})
    with torch.no_grad():
        dist.std_param[:] = torch.tensor([0.2, 0.9, 3.0])  # as a collapsing run's std drifts up
    dist.update(torch.zeros(4, 3))
    torch.testing.assert_close(dist.std[0], torch.tensor([0.2, 0.5, 0.5]))
    assert "std_range" not in runner_cfg(TrainCfg(method="state_only", fixed_std=None))["actor"]["distribution_cfg"]
    with pytest.raises(ConfigError, match="max_std must be >= init_std"):
        TrainCfg(fixed_std=None, init_std=1.0, max_std=0.5)


def test_failure_focused_starts_go_one_bin_before_recent_failures():
    # 10 bins of 10 frames; one recent failure in bin 6: a share s of the starts lands in bin 5, the
    # rest follows the adaptive distribution (with alpha tiny, almost uniform)
    share = 0.3
    sampler = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg(alpha=1e-6, failure_share=share, kernel_size=0))
    generator = torch.Generator().manual_seed(0)
    before = sampler.sample(20000, generator)
    assert before.min() >= 0 and before.max() < 100
    sampler.record(torch.tensor([64]))
    frames = sampler.sample(20000, generator)
    bins = torch.bincount(frames // 10, minlength=10).double() / frames.numel()
    p = sampler.probabilities()
    expected = (1 - share) * p
    expected[5] += share
    torch.testing.assert_close(bins, expected, atol=0.01, rtol=0)
    # a failure in the first bin starts in that bin (there is none before it)
    first = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg(failure_share=1.0))
    first.record(torch.tensor([3]))
    assert bool((first.sample(100, generator) // 10 == 0).all())
    # only the last failure_memory failures count, and they survive a checkpoint
    memory = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg(failure_share=1.0, failure_memory=2))
    memory.record(torch.tensor([95, 15, 25]))
    assert memory.recent.tolist() == [1, 2]
    restored = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg(failure_share=1.0, failure_memory=2))
    restored.load_state_dict(memory.state_dict())
    assert restored.recent.tolist() == [1, 2]
    assert set((restored.sample(200, generator) // 10).tolist()) == {0, 1}


def test_without_a_failure_share_the_sampler_is_beyondmimics():
    a = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg())
    a.record(torch.tensor([64]))
    assert a.recent.numel() == 0
    b = AdaptiveSampler(100, 10.0, 100, AdaptiveCfg(failure_share=0.3))
    with pytest.raises(ConfigError, match="failure_share"):
        AdaptiveCfg(failure_share=1.5)
    assert b.recent.numel() == 0


def test_task_takes_the_sampler_settings():
    env = _env(adaptive={"failure_share": 0.3})
    assert motion_command(env).sampler.cfg.failure_share == 0.3
    env.close()


def test_still_start_puts_the_root_on_the_reference_and_keeps_the_joint_noise():
    for start, root_moved in (("still", False), ("kicked", True)):
        env = _env(start_noise=start)
        env.reset()
        m = motion_command(env).state
        frames = m.time.clone()
        root = env.sim.qpos[:, :7].double()
        reference = torch.cat([m.root_pos[frames], m.root_quat[frames]], dim=1).double()
        joints = env.sim.qpos[:, 7 : 7 + 29].double() - m.joint_pos[frames].double()
        assert bool((root - reference).abs().max() > 1e-4) == root_moved
        assert 1e-3 < float(joints.abs().max()) <= 0.1 + 1e-6  # the joints' +-0.1 rad in both starts
        env.close()
    with pytest.raises(ConfigError, match="start_noise must be one of"):
        tracking_env_cfg(sitting_clip, start_noise="shaken")


def test_pose_std_scale_and_tight_terms_read_the_same_error():
    from contactmimic.tasks.humanoid.tracking import tracking_state

    env = _env(pose_std_scale=0.5, tight_std=0.1)
    env.reset()
    env.step(torch.full((2, env.num_actions), 0.3))  # off the reference, so the errors are not zero
    terms = dict(env.reward_manager._terms)
    errors = tracking_state(env).errors
    for name, kind, std in (
        ("body_pos", "body_pos", 0.15),
        ("anchor_ori", "anchor_ori", 0.2),
        ("body_pos_tight", "body_pos", 0.1),
        ("anchor_pos_tight", "anchor_pos", 0.1),
    ):
        assert float(errors[kind].min()) > 0
        torch.testing.assert_close(terms[name](env), torch.exp(-errors[kind] / std**2))
    assert "body_pos_tight" not in dict(_env().reward_manager._terms)
    with pytest.raises(ConfigError, match="tight_std must be positive"):
        tracking_env_cfg(sitting_clip, tight_std=0.0)


def test_evaluation_refuses_an_unknown_start():
    from contactmimic.eval.contact_eval import evaluate_contact

    with pytest.raises(ConfigError, match=r"unknown start 'shaken'; valid: \['kicked', 'still'\]"):
        evaluate_contact({"a": ["model_0.pt"]}, start="shaken")


def test_study_sweep_refuses_an_unknown_start():
    from contactmimic.bench.contactmimic import ContactMimicCfg

    with pytest.raises(ConfigError, match=r"Unknown start 'stil'\. Did you mean 'still'"):
        ContactMimicCfg(motion="wipe_whiteboard", start="stil")


def test_feet_term_reads_the_ankles_world_positions():
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES, BodyFrames

    env = _env(feet_std=0.1)
    env.reset()
    env.step(torch.full((2, env.num_actions), 0.3))
    m = motion_command(env).state
    pos = BodyFrames(env).get(env)[0]
    feet = [TRACKED_BODIES.index("left_ankle_roll_link"), TRACKED_BODIES.index("right_ankle_roll_link")]
    d = pos[:, feet] - m.body_pos[m.time][:, feet]
    by_hand = torch.exp(-(d.square().sum(-1).mean(-1)) / 0.01)
    term = dict(env.reward_manager._terms)["feet_pos"]
    assert float(d.norm(dim=-1).max()) > 1e-3
    torch.testing.assert_close(term(env), by_hand)
    with pytest.raises(ConfigError, match="feet_std must be positive"):
        tracking_env_cfg(sitting_clip, feet_std=-1.0)


def test_torso_term_reads_the_torso_links_world_position():
    from contactmimic.tasks.humanoid.mdp import WorldPositionReward
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES, BodyFrames

    env = _env(torso_std=0.1)
    env.reset()
    env.step(torch.full((2, env.num_actions), 0.3))
    m = motion_command(env).state
    torso = TRACKED_BODIES.index("torso_link")
    d = BodyFrames(env).get(env)[0][:, torso] - m.body_pos[m.time][:, torso]
    term = dict(env.reward_manager._terms)["torso_pos"]
    assert float(d.norm(dim=-1).max()) > 1e-3
    torch.testing.assert_close(term(env), torch.exp(-d.square().sum(-1) / 0.01))
    with pytest.raises(ConfigError, match="torso_std must be positive"):
        tracking_env_cfg(sitting_clip, torso_std=0.0)
    with pytest.raises(ConfigError, match=r"\['chest'\] not tracked"):
        WorldPositionReward(env, bodies=("chest",))


def test_push_scale_scales_the_pushes_ranges_and_zero_drops_them():
    from contactmimic.tasks.humanoid.config import PUSH_ANGULAR, PUSH_LINEAR

    for scale in (1.0, 0.5):
        push = tracking_env_cfg(sitting_clip, push_scale=scale).events["push"]
        assert push.params["linear"] == pytest.approx([scale * v for v in PUSH_LINEAR])
        assert push.params["angular"] == pytest.approx([scale * v for v in PUSH_ANGULAR])
    events = tracking_env_cfg(sitting_clip, push_scale=0.0).events
    assert "push" not in events and {"link_masses", "floor_friction"} <= set(events)  # the rest stays
    with pytest.raises(ConfigError, match="push_scale must be 0"):
        tracking_env_cfg(sitting_clip, push_scale=-0.5)


def test_support_termination_ends_an_episode_on_the_torsos_uncommanded_contact():
    env = _env(support_termination=("torso_link",))
    env.reset()
    term = next(t for name, t, *_ in env.termination_manager._terms if name == "support")
    assert not bool(term(env).any())  # standing at the clip's first frame: nothing touches the torso
    qpos = env.sim.qpos.clone()
    qpos[1, 2] = 0.08  # world 1 lies on the floor, its torso on it
    qpos[1, 3:7] = torch.tensor([0.7071, 0.0, 0.7071, 0.0], dtype=qpos.dtype)
    env.sim.reset(torch.tensor([1]), qpos=qpos[1:2], qvel=torch.zeros(1, env.model.nv, dtype=qpos.dtype))
    env.sim.step()
    env.sensordata.copy_(env.sim.sensordata)
    assert term(env).tolist() == [False, True]
    from contactmimic.runs.policy_file import replay_overrides

    assert replay_overrides({"support_termination": ["torso_link"], "push_scale": 0.0, "tight_std": 0.1}) == {
        "tight_std": 0.1
    }  # the evaluation ends every policy's episodes by the same falls
    with pytest.raises(ConfigError, match="support_termination: no link contact sensor for \\['tail'\\]"):
        tracking_env_cfg(sitting_clip, support_termination=("tail",))


def test_contact_reward_scale_scales_both_contact_weights():
    from contactmimic.motion.library import library_clip

    wipe = lambda: library_clip("wipe_whiteboard")  # noqa: E731  (a clip with a contact command)
    base, half = (tracking_env_cfg(wipe, contact_reward_scale=k).rewards for k in (1.0, 0.5))
    for name, weight in (("contact_match", 4.0), ("contact_distance", 3.0)):
        assert base[name].weight == weight and half[name].weight == 0.5 * weight
    assert half["body_pos"].weight == base["body_pos"].weight
    with pytest.raises(ConfigError, match="contact_reward_scale must be positive"):
        tracking_env_cfg(wipe, contact_reward_scale=0.0)


def test_contact_ramp_ramps_only_the_two_contact_rewards():
    from contactmimic.motion.library import library_clip

    wipe = lambda: library_clip("wipe_whiteboard")  # noqa: E731
    rewards = tracking_env_cfg(wipe, contact_ramp=[36000, 48000]).rewards  # a JSON list from --set
    assert rewards["contact_match"].ramp == (36000, 48000) and rewards["contact_distance"].ramp == (36000, 48000)
    assert all(term.ramp is None for name, term in rewards.items() if not name.startswith("contact_"))
    assert tracking_env_cfg(wipe).rewards["contact_match"].ramp is None
    with pytest.raises(ConfigError, match="ramp must be"):
        tracking_env_cfg(wipe, contact_ramp=[48000, 36000])
