"""A CONTACTMimic sweep scores its exported ONNX policies and probes those same files (their layers
equal to the torch checkpoint's); restored from a committed results folder on another machine it
retrains nothing. Its own module, so pytest-xdist runs it beside the other sweep tests."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from contactmimic.errors import ConfigError


@pytest.mark.slow
def test_contactmimic_sweep_probes_the_onnx_files_it_scores(tmp_path):
    """The tables score the exported ONNX policies and the probes read those same files' layers (the
    graph's outputs extended), equal to the torch checkpoint's; a rerun redoes nothing, and a study
    continued elsewhere from its committed ``eval/`` and ``policies/`` probes them without retraining."""
    from contactmimic.bench.contactmimic import ContactMimicCfg, run_contactmimic
    from contactmimic.envs.env import ContactEnv
    from contactmimic.eval.probes import ActivationRecorder
    from contactmimic.registry import make_env_cfg
    from contactmimic.rl.runner import actor_from_checkpoint, latest_checkpoint
    from contactmimic.runs.policy_file import policy_actor

    cfg = ContactMimicCfg(
        motion="sit_and_squat",
        variants=("contactmimic",),
        seeds=(0,),
        iterations=1,
        num_envs=4,
        num_steps_per_env=4,
        episodes=2,
        out=str(tmp_path / "cm"),
        workers=1,
        deployable=True,
        probes=True,
    )
    results = json.loads(Path(run_contactmimic(cfg)["results"]).read_text())
    assert results["methods"]["contactmimic"][0].endswith(".onnx")
    assert "contactmimic" in results["probes"] and results["probes"]["contactmimic"]
    eval_dir = tmp_path / "cm" / "eval"
    probes = json.loads((eval_dir / "contactmimic_it1_s0_probes.json").read_text())
    assert probes["policies"][0].endswith(".onnx")

    checkpoint = latest_checkpoint(tmp_path / "cm" / "train" / "contactmimic_s0")
    env = ContactEnv(make_env_cfg("motion-sit_and_squat", num_envs=3, state_estimation=False))
    obs = env.reset()
    by_onnx = policy_actor(probes["policies"][0], env, record_layers=True)
    torch_actor = actor_from_checkpoint(checkpoint, env)
    recorder = ActivationRecorder(torch_actor)
    with torch.inference_mode():
        torch.testing.assert_close(by_onnx(obs), torch_actor(obs), atol=1e-5, rtol=1e-5)
    recorder.close()
    expected = recorder.arrays()
    assert set(by_onnx.layers) == set(expected) and len(expected) >= 3  # input and the hidden layers
    for name, chunks in by_onnx.layers.items():
        np.testing.assert_allclose(chunks[0], expected[name], atol=1e-5, rtol=1e-5)
    env.close()

    stamps = {p: p.stat().st_mtime_ns for p in eval_dir.glob("*.json")}
    run_contactmimic(cfg)
    assert {p: p.stat().st_mtime_ns for p in eval_dir.glob("*.json")} == stamps
    committed = tmp_path / "committed"  # what a results folder keeps: results.json (here without probes), policies/
    shutil.copytree(tmp_path / "cm" / "policies", committed / "policies")
    (committed / "results.json").write_text(json.dumps(results | {"probes": {}}))
    fresh = replace(cfg, out=str(tmp_path / "elsewhere"), restore_from=str(committed))  # another machine
    again = json.loads(Path(run_contactmimic(fresh)["results"]).read_text())
    assert not (tmp_path / "elsewhere" / "train").exists()  # nothing retrained
    assert again["results"] == results["results"]
    with pytest.raises(ConfigError, match="iterations=1"):
        run_contactmimic(replace(fresh, iterations=2, out=str(tmp_path / "other")))
    with pytest.raises(ConfigError, match="task overrides"):  # a study trained otherwise is not this one
        run_contactmimic(replace(fresh, set=("action_saturation=true",), out=str(tmp_path / "other")))
    assert again["probes"] == results["probes"]  # the seeded protocol on the same files


def test_set_reaches_every_training_and_a_bad_one_gets_one_line(tmp_path, capsys):
    from dataclasses import asdict

    from contactmimic.bench.contactmimic import ContactMimicCfg, _run_dir, _train_job
    from contactmimic.cli import main
    from contactmimic.rl.runner import latest_checkpoint, load_checkpoint

    assert (
        main(
            [
                "bench",
                "contactmimic",
                "--motion",
                "sit_and_squat",
                "--out",
                str(tmp_path / "bad"),
                "--set",
                "action_saturaton=true",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "action_saturation" in err[0]  # the valid names are listed
    assert not (tmp_path / "bad").exists()
    cfg = ContactMimicCfg(
        motion="sit_and_squat",
        variants=("keypoint",),
        seeds=(0,),
        iterations=1,
        num_envs=2,
        num_steps_per_env=2,
        out=str(tmp_path / "cm"),
        deployable=True,
        set=("action_saturation=true",),
    )
    assert cfg.task_overrides() == {"state_estimation": False, "action_saturation": True}
    _train_job(asdict(cfg), "keypoint", 0)
    run = load_checkpoint(latest_checkpoint(_run_dir(cfg, "keypoint", 0)))["run"]
    assert run["task_overrides"] == {"state_estimation": False, "action_saturation": True}
