"""Sim-to-sim trials (``eval.sim2sim``): the randomization stays in training's ranges and is seeded,
the control latency holds the previous targets for its PD steps (worked by hand), a fall is read
from the torso as training's termination reads it, and bad input gets one clear line."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from contactmimic.errors import ConfigError
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.runs.export import env_metadata
from contactmimic.tasks.humanoid.config import build_tracking_scene
from deploy_env import deploy_env


def _meta() -> dict:
    env = deploy_env()
    meta = env_metadata(env, ["actor"]) | {"history_group": None}
    env.close()
    return meta


def test_randomization_in_training_ranges_and_seeded():
    from contactmimic.assets.g1.robot import body_names
    from contactmimic.eval.sim2sim import randomize_model

    clip = sitting_clip()
    nominal = build_tracking_scene(clip).model
    draws = []
    for seed in (0, 0, 1):
        model = build_tracking_scene(clip).model
        drawn = randomize_model(model, clip, np.random.default_rng(seed))
        bodies = [model.body(n).id for n in body_names()]
        keep = nominal.body_mass[bodies] > 0
        ratio = model.body_mass[bodies][keep] / nominal.body_mass[bodies][keep]
        assert ratio.min() >= 0.9 and ratio.max() <= 1.1 and ratio.std() > 0
        floor = model.geom("floor").id
        scale = model.geom_friction[floor, 0] / nominal.geom_friction[floor, 0]
        assert 0.3 <= scale <= 1.6 and scale == pytest.approx(drawn["floor_friction_scale"], abs=1e-3)
        loss = model.dof_frictionloss[6:]
        assert loss.min() >= 0.0 and loss.max() <= 0.3 and loss.std() > 0
        draws.append(model.body_mass.copy())
    np.testing.assert_array_equal(draws[0], draws[1])
    assert not np.array_equal(draws[0], draws[2])


@pytest.mark.parametrize("latency", [0, 3])
def test_latency_holds_the_previous_targets_for_its_pd_steps(latency):
    from contactmimic.deploy.sim2sim import Sim2Sim

    clip = sitting_clip()
    runner = Sim2Sim(_meta(), clip)
    runner.latency_steps = latency
    runner.reset(0)
    previous = runner.targets.copy()
    data = mujoco.MjData(runner.model)  # the same start, stepped by hand below
    data.qpos[:], data.qvel[:] = runner.data.qpos, runner.data.qvel
    action = np.full(len(previous), 0.5)
    runner.act(action)
    new = np.clip(
        runner.default + runner.action_scale * np.clip(action, -runner.action_clip, runner.action_clip)
        if runner.action_clip
        else runner.default + runner.action_scale * action,
        runner.ctrl_low,
        runner.ctrl_high,
    )
    np.testing.assert_allclose(runner.targets, new)
    for k in range(runner.decimation):
        target = previous if k < latency else new
        q, qd = data.qpos[runner._qadr], data.qvel[runner._dadr]
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[runner._dadr] = np.clip(
            runner.kp * (target - q) - runner.kd * qd, -runner.effort, runner.effort
        )
        mujoco.mj_step(runner.model, data)
    np.testing.assert_allclose(runner.data.qpos, data.qpos, atol=1e-12)


def test_bad_trial_settings_get_one_clear_error():
    from contactmimic.eval.sim2sim import TrialCfg, run_trial

    for field, value, message in (
        ("runs", 0, "runs must be at least 1"),
        ("latency_ms", -1, "latency_ms"),
        ("joint_noise", -0.1, "joint_noise"),
    ):
        with pytest.raises(ConfigError, match=message):
            TrialCfg(**{field: value})
    with pytest.raises(ConfigError, match="setting must be one of"):
        run_trial("unused.onnx", sitting_clip(), "maybe", TrialCfg(), 0)


@pytest.mark.slow
def test_trials_of_an_untrained_policy_on_the_sitting_clip(tmp_path):
    """The untrained policy holds about the default standing pose while the reference sits down: by
    the clip's end the torso is far more than 0.25 m above the reference's, so every trial falls
    (and none succeeds); the records are seeded, and the CLI writes them."""
    import json

    from contactmimic.cli import main
    from contactmimic.eval.sim2sim import TrialCfg, run_trials
    from contactmimic.rl.configs import TrainCfg
    from contactmimic.rl.runner import latest_checkpoint
    from contactmimic.runs.export import export_onnx
    from contactmimic.runs.train import train

    cfg = TrainCfg(method="state_only", iterations=1, num_steps_per_env=4, seed=0, save_interval=1)
    run = train(
        "sit-chair",
        cfg,
        num_envs=2,
        num_threads=1,
        run_dir=tmp_path / "run",
        task_overrides={"state_estimation": False, "randomize": False},
    )
    onnx_path = export_onnx(latest_checkpoint(run), tmp_path / "policy.onnx")
    clip = sitting_clip()
    torso = clip.body_names.index("torso_link")
    assert clip.body_pos_w[0, torso, 2] - clip.body_pos_w[-1, torso, 2] > 0.3  # the reference sits down
    result = run_trials(onnx_path, clip, TrialCfg(runs=2))
    assert all(t["fell"] and not t["success"] for t in result["trials"])
    assert result["summary"]["on"]["success"] == 0.0 and result["summary"]["off"]["fell"] == 1.0
    again = run_trials(onnx_path, clip, TrialCfg(runs=2))
    assert [t["fell_at_step"] for t in again["trials"]] == [t["fell_at_step"] for t in result["trials"]]
    clip_file = clip.save(tmp_path / "sit.npz")
    out = tmp_path / "trials.json"
    assert main(["sim2sim", str(onnx_path), "--clip", str(clip_file), "--runs", "1", "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    assert len(record["trials"]) == 2 and record["command"].startswith("contactmimic sim2sim")
    assert main(["sim2sim", str(onnx_path), "--clip", str(clip_file), "--motion", "wipe_whiteboard"]) == 2
    assert main(["sim2sim", str(latest_checkpoint(run)), "--clip", str(clip_file)]) == 2  # a checkpoint
    assert main(["sim2sim", str(onnx_path)]) == 2  # sit-chair is not a library motion: name one
