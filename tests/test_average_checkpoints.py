"""``scripts/average_checkpoints.py`` on hand-made checkpoints: the actor's floating-point entries are
the means (the normalizer's std recomputed from the mean variance, its count the last one's), the
rest is the last checkpoint's, only iterations from ``--first`` on are taken, and too few is one line."""

from __future__ import annotations

import subprocess
import sys

import torch
from tests.script_module import load_script


def _checkpoint(path, value: float, iteration: int) -> None:
    torch.save(
        {
            "actor_state_dict": {
                "mlp.0.weight": torch.full((2, 2), value),
                "obs_normalizer._mean": torch.full((3,), value),
                "obs_normalizer._var": torch.full((3,), value**2),
                "obs_normalizer._std": torch.full((3,), abs(value)),
                "obs_normalizer.count": torch.tensor(iteration),
            },
            "critic_state_dict": {"mlp.0.weight": torch.full((1,), value)},
            "iter": iteration,
        },
        path,
    )


def test_the_average_by_hand(tmp_path):
    for value, iteration in ((1.0, 100), (2.0, 150), (3.0, 200), (9.0, 50)):
        _checkpoint(tmp_path / f"model_{iteration}.pt", value, iteration)
    module = load_script("average_checkpoints")
    paths = module.checkpoints_from(tmp_path, 100)
    assert [p.name for p in paths] == ["model_100.pt", "model_150.pt", "model_200.pt"]  # model_50 is before --first
    out = module.average(paths)
    actor = out["actor_state_dict"]
    assert torch.equal(actor["mlp.0.weight"], torch.full((2, 2), 2.0))
    assert torch.allclose(actor["obs_normalizer._var"], torch.full((3,), (1 + 4 + 9) / 3))
    assert torch.allclose(actor["obs_normalizer._std"], torch.full((3,), ((1 + 4 + 9) / 3) ** 0.5))
    assert int(actor["obs_normalizer.count"]) == 200
    assert torch.equal(out["critic_state_dict"]["mlp.0.weight"], torch.full((1,), 3.0)) and out["iter"] == 200
    assert out["averaged_from"] == ["model_100.pt", "model_150.pt", "model_200.pt"]


def test_too_few_checkpoints_is_one_line(tmp_path):
    _checkpoint(tmp_path / "model_100.pt", 1.0, 100)
    script = str(load_script("average_checkpoints").__file__)
    bad = subprocess.run(
        [sys.executable, script, str(tmp_path), "--first", "100", "--out", str(tmp_path / "avg.pt")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip() == f"average_checkpoints.py: fewer than two checkpoints from 100 in {tmp_path}"
    assert not (tmp_path / "avg.pt").exists()
