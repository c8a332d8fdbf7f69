"""The contact-controllability protocol: its statistics on synthetic outcomes, per-episode metrics
from a hand-built log, and a tiny end-to-end run (two 1-iteration policies, 4 conditions, report)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from contactmimic.eval.contact_eval import EpisodeLog, episode_metrics, load_results, summarize, write_report


def _episode(**values) -> dict:
    from contactmimic.eval.contact_eval import METRICS

    return dict.fromkeys(METRICS, 0.0) | values


def test_statistics_on_synthetic_outcomes():
    rng = np.random.default_rng(0)
    # 3 seeds x 100 episodes, contacts made with a true mean of 2.0 (+-1 uniform), F1 undefined in a quarter
    by_seed = [
        [
            _episode(contact_bodies=2.0 + rng.uniform(-1, 1), contact_f1=np.nan if i % 4 == 0 else 0.8)
            for i in range(100)
        ]
        for _ in range(3)
    ]
    out = summarize(by_seed)
    est = out["contact_bodies"]
    values = [e["contact_bodies"] for eps in by_seed for e in eps]
    assert est["mean"] == pytest.approx(np.mean(values)) and abs(est["mean"] - 2.0) < 0.15
    assert est["ci95"][0] < est["mean"] < est["ci95"][1] and est["n"] == 300
    # about the normal interval: 2 x 1.96 x 0.577 / sqrt(300) = 0.13
    assert 0.08 < est["ci95"][1] - est["ci95"][0] < 0.25
    assert out["contact_f1"]["mean"] == pytest.approx(0.8) and out["contact_f1"]["n"] == 225  # undefined left out
    assert summarize([[_episode(object_displacement=np.nan)]])["object_displacement"] is None


def test_episode_metrics_from_a_hand_built_log():
    t, b, p = 6, 2, 1
    commanded = np.zeros((t, b, p), bool)
    commanded[2:, 0] = True
    measured = commanded.copy()
    measured[5, 0] = False  # made 3 of 4 commanded steps
    log = EpisodeLog(
        commanded=commanded,
        original=commanded,
        measured=measured,
        forces=measured * 10.0,
        torques=np.full((t, 2), 3.0),
        body_pos=np.zeros((t, 2, 3)),
        reference_pos=np.zeros((t, 2, 3)),
        object_pos=np.zeros((t, 0, 3)),
        joint_pos=np.zeros((t, 2)),
        terminated=True,
    )
    m = episode_metrics(log, dt=0.02, joint_names=["left_knee_joint", "waist_yaw_joint"])
    assert m["contact_precision"] == 1.0 and m["contact_recall"] == 0.75 and m["contact_f1"] == pytest.approx(6 / 7)
    assert m["contact_bodies"] == 1.0 and m["contact_steps"] == pytest.approx(3 / 6)
    assert m["contact_impulse"] == pytest.approx(3 * 10.0 * 0.02) and m["key_torque"] == 3.0
    assert m["terminated"] == 1.0 and m["length"] == 6.0 and np.isnan(m["object_displacement"])
    assert np.isnan(m["object_lift"])  # no free object: nothing to lift
    # split by pair: body 0 is the motion's (3 of 6 steps); body 1 touches on steps 0 and 1, never asked to
    other = measured.copy()
    other[:2, 1] = True
    m = episode_metrics(
        EpisodeLog(**{**log.__dict__, "measured": other}), dt=0.02, joint_names=["left_knee_joint", "waist_yaw_joint"]
    )
    assert m["contact_steps"] == pytest.approx(5 / 6)
    assert m["contact_steps_motion"] == pytest.approx(3 / 6) and m["contact_steps_other"] == pytest.approx(2 / 6)
    nothing = EpisodeLog(**{**log.__dict__, "original": np.zeros_like(commanded)})
    assert np.isnan(
        episode_metrics(nothing, dt=0.02, joint_names=["left_knee_joint", "waist_yaw_joint"])["contact_steps_motion"]
    )


def test_contact_steps_per_part_by_hand():
    """Two parts: the clip puts body 0 on part 0 (steps 0-3) and body 1 on part 1 (steps 2-5); the
    robot keeps body 0 on part 0 for steps 0-1 only, body 1 on part 1 for all six, and body 0 on part 1
    at step 5 (a pair the clip never makes: not part 1's)."""
    t, b, p = 6, 2, 2
    original = np.zeros((t, b, p), bool)
    original[:4, 0, 0] = True
    original[2:, 1, 1] = True
    measured = np.zeros((t, b, p), bool)
    measured[:2, 0, 0] = True
    measured[:, 1, 1] = True
    measured[5, 0, 1] = True
    log = EpisodeLog(
        commanded=original,
        original=original,
        measured=measured,
        forces=np.zeros((t, b, p)),
        torques=np.zeros((t, 2)),
        body_pos=np.zeros((t, 2, 3)),
        reference_pos=np.zeros((t, 2, 3)),
        object_pos=np.zeros((t, 0, 3)),
        joint_pos=np.zeros((t, 2)),
        terminated=False,
    )
    m = episode_metrics(log, dt=0.02, joint_names=["left_knee_joint", "waist_yaw_joint"], part_names=("seat", "back"))
    assert m["contact_steps_part:seat"] == pytest.approx(2 / 6) and m["contact_steps_part:back"] == 1.0
    none_on_back = EpisodeLog(**{**log.__dict__, "original": original * np.array([True, False])})
    m = episode_metrics(
        none_on_back, dt=0.02, joint_names=["left_knee_joint", "waist_yaw_joint"], part_names=("seat", "back")
    )
    assert np.isnan(m["contact_steps_part:back"])  # the clip puts nothing on it in this episode
    assert set(summarize([[m]])) >= {"contact_steps_part:seat", "contact_steps_part:back"}


@pytest.mark.slow
def test_protocol_end_to_end_on_a_tiny_run(tmp_path, capsys):
    from contactmimic.cli import main
    from contactmimic.rl.configs import TrainCfg
    from contactmimic.rl.runner import latest_checkpoint
    from contactmimic.runs.train import train

    cfg = TrainCfg(method="state_only", iterations=1, num_steps_per_env=4, seed=0, save_interval=1)
    runs = {}
    for name, task in (("contactmimic", "motion-kick_chair"), ("keypoint", "motion-kick_chair-keypoint")):
        run = train(task, cfg, num_envs=4, num_threads=1, run_dir=tmp_path / name)
        runs[name] = latest_checkpoint(run)
    capsys.readouterr()  # training's own output
    out = tmp_path / "eval"
    args = [
        "eval-contact",
        "--method",
        f"contactmimic={runs['contactmimic']}",
        f"keypoint={runs['keypoint']}",
        "--episodes",
        "2",
        "--out",
        str(out),
        "--num-threads",
        "1",
        "--probes",
        "--video",
    ]
    assert main(args) in (0, 3)  # 3: no GL for the video here
    printed = json.loads(capsys.readouterr().out)
    assert len(printed["contacts_made"]) == 8  # 2 methods x 4 conditions
    results = load_results(out / "results.json")
    cells = {(r["method"], r["condition"]): r for r in results["results"]}
    assert len(cells) == 8 and results["tasks"]["keypoint"] == "motion-kick_chair-keypoint"
    for (_, condition), r in cells.items():
        assert len(r["episodes_by_seed"][0]) == 2
        if condition.endswith("-off"):  # nothing commanded: recall undefined everywhere
            assert r["metrics"]["contact_recall"] is None
    text = (out / "report.md").read_text()
    assert "## Keypoints of the original clip" in text and "## Keypoints of the inflated clip" in text
    per_seed = text[text.index("## Per seed, keypoints of the original clip") :].splitlines()
    rows = per_seed[4:6]  # one seed per method here
    assert [r.split(" | ")[0] for r in rows] == ["| contactmimic", "| keypoint"], rows
    first = cells[("contactmimic", "original-on")]["episodes_by_seed"][0]
    mpjpe_on = np.mean([e["mpjpe_global_mm"] for e in first])
    assert f"| {mpjpe_on:.0f} / " in rows[0]  # the episode mean with the command on, then off
    assert (out / "contact_f1.png").stat().st_size > 1000
    assert "## Linear probes of contactmimic's actor" in text
    probed = results["probes"]["contactmimic"]
    assert "input" in probed and any(k.startswith("hidden_") for k in probed)
    write_report(results, tmp_path / "again")  # renders from the saved JSON
    assert (tmp_path / "again" / "report.md").read_text() == text
    assert main(["eval-contact", "--method", "x"]) == 2
    if (out / "on_off.mp4").exists():
        from contactmimic.video import read_mp4

        assert read_mp4(out / "on_off.mp4").shape[2] == 2 * 480  # command on | off


def test_evaluation_observes_the_command_clean():
    """Training observes the contact command with +-0.1 noise; the protocol's envs see exact 0/1."""
    import torch

    from contactmimic.envs.env import ContactEnv
    from contactmimic.eval.contact_eval import CLEAN_OBSERVATIONS
    from contactmimic.motion.augment import AugmentCfg
    from contactmimic.registry import make_env_cfg

    observed = {}
    for name, extra in (("train", {}), ("eval", CLEAN_OBSERVATIONS)):
        env = ContactEnv(
            make_env_cfg(
                "motion-kick_chair",
                num_envs=2,
                num_threads=1,
                randomize=False,
                augment=AugmentCfg(condition="original-on"),
                **extra,
            )
        )
        obs = env.step(torch.zeros(env.num_envs, env.num_actions))[0]["actor"]
        width = dict(env.observation_manager.layout["actor"])["contact_command"]
        observed[name] = (obs[:, -width:], env.commands["contact"].flatten(1).float())
        env.close()
    noisy, command = observed["train"]
    assert (noisy - command).abs().max() > 0.0
    clean, command = observed["eval"]
    torch.testing.assert_close(clean, command, rtol=0, atol=0)


def test_the_video_starts_as_the_table_does(monkeypatch, tmp_path):
    """``eval-contact --start still --video``: the video's two envs are built with the table's start, not
    training's kicks (a kicked episode of the shipped sit_and_squat falls in its first second, while the
    still-start table has no fall); an unknown start is one clear error before any env is built."""
    from contactmimic import registry
    from contactmimic.errors import ConfigError
    from contactmimic.eval.contact_eval import render_on_off

    class BuiltError(Exception):
        pass

    seen = []

    def record(task, **kwargs):
        seen.append((task, kwargs["start_noise"], kwargs["augment"].condition))
        raise BuiltError

    monkeypatch.setattr(registry, "make_env_cfg", record)
    policy = Path(__file__).resolve().parents[1] / "src/contactmimic/policies/sit_and_squat.onnx"
    with pytest.raises(BuiltError):
        render_on_off(policy, tmp_path / "v.mp4", start="still")
    assert seen == [("motion-sit_and_squat", "still", "original-on")]
    with pytest.raises(ConfigError, match=r"unknown start 'pushed'; valid: \['kicked', 'still'\]"):
        render_on_off(policy, tmp_path / "v.mp4", start="pushed")
