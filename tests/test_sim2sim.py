"""The sim-to-sim deployment runner: its observation, rebuilt from encoders, the torso IMU and the
reference, equals the training env's for the same replayed state; an exported policy runs in it at
1 kHz PD; the contact command switches mid-episode; undeployable policies are refused clearly."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.errors import ConfigError
from contactmimic.motion.library.sitting import sitting_clip
from contactmimic.motion.scene import clip_props, clip_qpos
from contactmimic.runs.export import env_metadata
from contactmimic.tasks.humanoid.commands import motion_command
from deploy_env import deploy_env


@pytest.mark.parametrize("frame", [0, 60, 150])
def test_observation_parity_with_the_training_env(frame):
    from contactmimic.deploy.sim2sim import Sim2Sim

    env = deploy_env()
    clip = sitting_clip()
    rng = np.random.default_rng(frame)
    qpos = torch.from_numpy(clip_qpos(env.model, clip, clip_props(clip))[frame : frame + 1].copy())
    qpos[:, 7:] += torch.from_numpy(rng.normal(0.0, 0.05, qpos.shape[1] - 7))  # a state off the reference
    qvel = torch.from_numpy(rng.normal(0.0, 0.3, (1, env.model.nv)))
    env.sim.reset(torch.tensor([0]), qpos=qpos, qvel=qvel)
    env.sync_sensors()  # as the env does after its own resets
    motion_command(env).set_time(frame)  # publishes the contact command of that frame
    action = torch.from_numpy(rng.uniform(-1, 1, (1, env.num_actions))).float()
    env.actions[:] = action
    expected = env.observation_manager.compute()["actor"][0].numpy()
    meta = env_metadata(env, ["actor"]) | {"history_group": None}
    env.close()
    runner = Sim2Sim(meta, clip)
    runner.data.qpos[:] = qpos[0].numpy()
    runner.data.qvel[:] = qvel[0].numpy()
    import mujoco

    mujoco.mj_forward(runner.model, runner.data)
    runner.time, runner.last_action = frame, action[0].numpy().astype(float)
    np.testing.assert_allclose(runner.observation(), expected, atol=1e-5)
    names = [n for n, _ in meta["state_layout"]["actor"]]
    assert "anchor_ori_error" in names and "anchor_pos_error" not in names and "base_lin_vel" not in names
    assert "base_ang_vel" in names and "projected_gravity" in names


def test_contact_command_switches_mid_episode():
    from contactmimic.deploy.sim2sim import Sim2Sim

    env = deploy_env()
    meta = env_metadata(env, ["actor"]) | {"history_group": None}
    env.close()
    clip = sitting_clip()
    runner = Sim2Sim(meta, clip)
    pelvis = clip.contact_body_names.index("pelvis")
    runner.time = clip.num_frames - 1  # seated: the clip commands the pelvis onto the seat
    assert runner.command()[pelvis].any()
    runner.set_contact("pelvis", False)
    assert not runner.command()[pelvis].any() and runner.command()[clip.contact_body_names.index("left_hip")].any()
    runner.set_contact("pelvis", None)
    assert runner.command()[pelvis].any()
    runner.time = 0
    runner.set_contact("pelvis", True)
    assert runner.command()[pelvis].any() and not runner.command()[clip.contact_body_names.index("torso")].any()
    with pytest.raises(ConfigError, match="pelvis"):
        runner.set_contact("tail", True)


@pytest.mark.slow
def test_exported_policy_runs_in_the_runner(tmp_path):
    from contactmimic.deploy.sim2sim import Sim2Sim, read_metadata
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
        run_dir=tmp_path / "deploy",
        task_overrides={"state_estimation": False, "randomize": False},
    )
    onnx_path = export_onnx(latest_checkpoint(run), tmp_path / "policy.onnx")
    meta = read_metadata(onnx_path)
    assert meta["kp"] and len(meta["kp"]) == 29 and meta["task_overrides"]["state_estimation"] is False
    runner = Sim2Sim.from_onnx(onnx_path, sitting_clip())
    out = runner.run(20, switches={10: {"pelvis": False}})
    assert out["pelvis_height"].shape == (20,) and np.isfinite(out["pelvis_height"]).all()
    pelvis = sitting_clip().contact_body_names.index("pelvis")
    assert not out["commanded"][10:, pelvis].any()
    from contactmimic.cli import main

    clip_file = sitting_clip().save(tmp_path / "sit.npz")
    assert main(
        [
            "deploy",
            str(onnx_path),
            "--clip",
            str(clip_file),
            "--steps",
            "12",
            "--switch",
            "5:pelvis=off",
            "--video",
            str(tmp_path / "onoff.mp4"),
        ]
    ) in (0, 3)  # 3: no GL here
    assert main(["deploy", str(onnx_path), "--switch", "5:pelvis=maybe", "--clip", str(clip_file)]) == 2
    assert main(["deploy", str(onnx_path)]) == 2  # neither --clip nor --motion
    if (tmp_path / "onoff.mp4").exists():
        from contactmimic.video import read_mp4

        frames = read_mp4(tmp_path / "onoff.mp4")
        assert frames.shape[2] == 2 * 480  # command on | off, side by side
    # a policy that observes the anchor position cannot deploy
    run = train("sit-chair", cfg, num_envs=2, num_threads=1, run_dir=tmp_path / "estimated")
    with pytest.raises(ConfigError, match="state_estimation=False"):
        Sim2Sim.from_onnx(export_onnx(latest_checkpoint(run), tmp_path / "estimated.onnx"), sitting_clip())


def test_train_rejects_unknown_task_overrides(tmp_path, capsys):
    from contactmimic.cli import main

    assert (
        main(
            [
                "train",
                "sit-chair",
                "--iterations",
                "1",
                "--num-envs",
                "2",
                "--runs",
                str(tmp_path),
                "--set",
                "state_estimaton=false",
            ]
        )
        == 2
    )
    assert "state_estimation" in capsys.readouterr().err  # the valid names are listed


def test_resume_refuses_other_task_overrides(tmp_path, capsys):
    from contactmimic.cli import main

    base = ["train", "sit-chair", "--iterations", "1", "--num-envs", "2", "--num-steps-per-env", "2"]
    assert main([*base, "--runs", str(tmp_path), "--set", "state_estimation=false"]) == 0
    run_dir = next(p.parent for p in tmp_path.rglob("model_*.pt"))
    last = lambda: max(int(p.stem.split("_")[1]) for p in run_dir.glob("model_*.pt"))  # noqa: E731
    first = last()
    capsys.readouterr()
    assert (
        main(
            [
                "train",
                "sit-chair",
                "--iterations",
                "2",
                "--resume",
                str(run_dir),
                "--set",
                "state_estimation=false",
                "action_saturation=true",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "would change it" in err[0]
    assert (
        main(["train", "sit-chair", "--iterations", "2", "--resume", str(run_dir), "--set", "state_estimation=false"])
        == 0
    )  # the same overrides: it continues
    assert last() > first
