"""Multi-GPU launch logic (the GPU run itself needs CUDA devices: rsl_rl joins an NCCL group), and
training on the Warp backend (on Warp's CPU device here)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from contactmimic.cli import main
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg
from contactmimic.rl.distributed import Rank, current_rank, torchrun_command


def test_rank_from_torchrun_environment():
    assert current_rank({}) == Rank(1, 0, 0) and not current_rank({}).distributed
    rank = current_rank({"WORLD_SIZE": "4", "RANK": "3", "LOCAL_RANK": "1"})
    assert rank.distributed and rank.device == "cuda:1" and rank.seed(10) == 13 and not rank.writes
    assert current_rank({"WORLD_SIZE": "4", "RANK": "0", "LOCAL_RANK": "0"}).writes
    with pytest.raises(ConfigError, match="inconsistent"):
        current_rank({"WORLD_SIZE": "2", "RANK": "2"})
    with pytest.raises(ConfigError, match="must be integers"):
        current_rank({"WORLD_SIZE": "two"})


def test_torchrun_command_reruns_the_cli():
    cmd = torchrun_command(["train", "sit-chair", "--gpus", "8"], 8)
    assert cmd[:3] == [sys.executable, "-m", "torch.distributed.run"]
    assert "--standalone" in cmd and "--nproc_per_node=8" in cmd
    assert cmd[-5:] == ["contactmimic.cli", "train", "sit-chair", "--gpus", "8"]


def test_gpus_without_cuda_is_a_clear_error(capsys):
    import torch

    if torch.cuda.device_count() >= 2:
        pytest.skip("this machine has two CUDA devices")
    assert main(["train", "press", "--gpus", "2"]) == 2
    assert "--gpus 2 needs 2 CUDA devices" in capsys.readouterr().err


def test_with_sim_replaces_every_part_and_names_bad_fields():
    mixed = with_sim(make_env_cfg("open-all", num_envs=7), backend="warp", device="cpu")
    assert {part.sim.backend for _, part in mixed.parts} == {"warp"}
    with pytest.raises(ConfigError, match="sim setting 'backnd'"):
        with_sim(make_env_cfg("press"), backnd="warp")


def test_training_on_the_warp_backend(tmp_path, capsys):
    pytest.importorskip("mujoco_warp", reason="the [gpu] extra is not installed")
    assert (
        main(
            [
                "train",
                "press",
                "--method",
                "state_only",
                "--backend",
                "warp",
                "--iterations",
                "2",
                "--num-envs",
                "4",
                "--num-steps-per-env",
                "8",
                "--runs",
                str(tmp_path),
            ]
        )
        == 0
    )
    run_dir = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["run_dir"]
    config = json.loads((Path(run_dir) / "config.json").read_text())
    assert (config["backend"], config["device"], config["world_size"]) == ("warp", "cpu", 1)
    assert sorted(p.name for p in (tmp_path.glob("press/*/model_*.pt"))) == ["model_0.pt", "model_1.pt"]
