"""Linear probes: a planted linear signal is recovered, an unrelated label and shuffled labels come out
at chance, the split keeps episodes whole, and activations are recorded layer by layer."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from contactmimic.errors import ConfigError
from contactmimic.eval.probes import ActivationRecorder, probe_layers, split_by_episode


def record_policy(actor: torch.nn.Module, observations: torch.Tensor) -> dict[str, np.ndarray]:
    """Run ``actor`` on ``observations`` (S, D) once, returning the recorded layers."""
    recorder = ActivationRecorder(actor)
    try:
        with torch.inference_mode():
            actor(observations)
    finally:
        recorder.close()
    return recorder.arrays()


def test_probe_recovers_a_planted_signal_and_controls_sit_at_chance():
    rng = np.random.default_rng(0)
    episodes = np.repeat(np.arange(40), 50)  # 40 episodes x 50 steps
    x = rng.normal(size=(len(episodes), 16))
    w = rng.normal(size=16)
    planted = x @ w > 0.3  # linear in the layer
    unrelated = rng.random(len(episodes)) < 0.4  # independent of the layer
    contact = np.stack([planted, unrelated], axis=1)
    reference = np.stack([planted ^ (rng.random(len(planted)) < 0.2), unrelated], axis=1)  # 80 % right, exact
    out = probe_layers({"hidden_0": x}, contact, episodes, reference=reference, body_names=["a", "b"])
    a, b = out["hidden_0"]["a"], out["hidden_0"]["b"]
    assert a["f1"] > 0.95  # recovered
    assert abs(a["shuffled"] - a["chance"]) < 0.08 and a["shuffled"] < 0.6  # the control is at chance
    assert abs(b["f1"] - b["chance"]) < 0.08  # nothing to find
    assert 0.7 < a["reference"] < 0.9 and b["reference"] == pytest.approx(1.0)


def test_split_keeps_episodes_whole():
    episodes = np.repeat(np.arange(10), 7)
    train, test = split_by_episode(episodes, 0.3, seed=1)
    assert not (train & test).any() and (train | test).all()
    assert set(episodes[train]).isdisjoint(set(episodes[test])) and len(set(episodes[test])) == 3
    with pytest.raises(ConfigError, match="2 episodes"):
        split_by_episode(np.zeros(5), 0.3)


def test_recorder_records_input_and_every_hidden_layer():
    actor = nn.Sequential(nn.Linear(6, 8), nn.ELU(), nn.Linear(8, 4), nn.ELU(), nn.Linear(4, 2))
    layers = record_policy(actor, torch.randn(5, 6))
    assert {k: v.shape for k, v in layers.items()} == {"input": (5, 6), "hidden_0": (5, 8), "hidden_1": (5, 4)}
    np.testing.assert_allclose(
        layers["hidden_1"],
        torch.nn.functional.elu(actor[2](actor[1](actor[0](torch.from_numpy(layers["input"]))))).detach().numpy(),
        atol=1e-6,
    )
    recorder = ActivationRecorder(actor)
    actor(torch.randn(3, 6))
    actor(torch.randn(2, 6))
    assert recorder.arrays()["hidden_0"].shape == (5, 8)  # accumulated over calls
    recorder.close()
    with pytest.raises(ConfigError, match="activation"):
        ActivationRecorder(nn.Linear(2, 2))


def test_recorder_follows_execution_not_registration():
    """rsl_rl registers its head before the encoder that feeds it: the layers must still come in the
    order they run, and the input is the encoder's."""

    class HeadFirst(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.head = nn.Sequential(nn.Linear(8, 3), nn.ELU())
            self.encoder = nn.Sequential(nn.Linear(5, 8), nn.ELU())

        def forward(self, x):
            return self.head(self.encoder(x))

    layers = record_policy(HeadFirst(), torch.randn(4, 5))
    assert [(k, v.shape) for k, v in layers.items()] == [("input", (4, 5)), ("hidden_0", (4, 8)), ("hidden_1", (4, 3))]
