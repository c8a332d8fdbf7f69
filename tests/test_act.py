"""ACT with tactile fusion: shapes through the model, the prior path at inference, temporal
ensembling on a known chunk sequence, the tactile image's tiles, config checks, and a tiny training
that must beat predicting the mean action."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactmimic.errors import ConfigError
from contactmimic.tactile.act import ACTConfig, ACTPolicy, TemporalEnsembler
from contactmimic.tactile.layout import TaxelLayout
from contactmimic.tactile.tactile_image import TactileImage

N = 1062


def _cfg(**kw):
    return ACTConfig(
        **(
            {
                "state_dim": 18,
                "action_dim": 18,
                "num_cameras": 2,
                "image_size": (64, 96),
                "chunk_size": 8,
                "d_model": 32,
                "n_heads": 4,
                "backbone_width": 8,
            }
            | kw
        )
    )


@pytest.mark.parametrize(
    "tactile,sparse", [("image", False), ("image", True), ("token", False), ("token", True), ("none", False)]
)
def test_shapes_through_the_model(tactile, sparse):
    torch.manual_seed(0)
    policy = ACTPolicy(_cfg(tactile=tactile, sparse=sparse))
    b = 3
    state, images = torch.randn(b, 18), torch.rand(b, 2, 3, 64, 96)
    touch = torch.randint(0, 4096, (b, 2 * N))
    actions = torch.randn(b, 8, 18)
    pred, mu, logvar = policy(state, images, touch, actions)
    assert pred.shape == (b, 8, 18) and mu.shape == (b, 32) and logvar.shape == (b, 32)
    losses = policy.loss(state, actions, images, touch, valid=torch.ones(b, 8, dtype=torch.bool))
    assert set(losses) == {"loss", "l1", "kl"} and torch.isfinite(losses["loss"])
    losses["loss"].backward()


def test_prior_path_at_inference_is_deterministic():
    torch.manual_seed(0)
    policy = ACTPolicy(_cfg()).eval()
    state, images, touch = torch.randn(2, 18), torch.rand(2, 2, 3, 64, 96), torch.randint(0, 4096, (2, 2 * N))
    with torch.no_grad():
        a, mu, logvar = policy(state, images, touch)
        b, _, _ = policy(state, images, touch)
    assert mu is None and logvar is None and torch.equal(a, b)  # z = 0: no sampling without actions
    with pytest.raises(ConfigError, match="tactile readings"):
        policy(state, images)


def test_temporal_ensembling_on_a_known_sequence():
    ens = TemporalEnsembler(chunk_size=3, coeff=0.5)
    # chunk predicted at step s holds 10 s + k for its k-th future step (action dim 1)
    outs = [float(ens(torch.tensor([[10.0 * s + k] for k in range(3)]))) for s in range(4)]
    w = np.exp(-0.5 * np.arange(3))
    assert outs[0] == pytest.approx(0.0)
    assert outs[1] == pytest.approx((w[0] * 1 + w[1] * 10) / w[:2].sum())  # step 1: chunk 0's k=1, chunk 1's k=0
    assert outs[2] == pytest.approx((w[0] * 2 + w[1] * 11 + w[2] * 20) / w.sum())
    assert outs[3] == pytest.approx((w[0] * 12 + w[1] * 21 + w[2] * 30) / w.sum())  # chunk 0 has expired
    with pytest.raises(ConfigError, match="chunk"):
        ens(torch.zeros(2, 1))


def test_tactile_image_puts_each_region_in_its_tile():
    layout = TaxelLayout.vendor()
    raw = torch.zeros(1, 2 * N, dtype=torch.int64)
    tip = layout.region("index_tip")
    raw[0, N + tip.start : N + tip.stop] = 4095  # the right hand's index fingertip fully pressed
    dense = TactileImage(layout, (200, 200))
    image = dense(raw)[0, 0]
    assert image.shape == (200, 200) and image.max() == 1.0
    lit = torch.nonzero(image > 0)
    assert lit[:, 1].min() >= 100  # only in the right hand's half
    # exactly the pixels that sample the tip's taxels
    assert torch.equal(image > 0, torch.isin(dense._index, torch.arange(N + tip.start, N + tip.stop)) & ~dense._empty)
    sparse = TactileImage(layout, (200, 200), sparse=True)
    raw[0, N + tip.start] = 0  # one taxel of the 9 released: the pooled tip value is 8/9 everywhere on the tile
    values = sparse(raw)[0, 0]
    assert torch.allclose(values[values > 0], torch.tensor(8 / 9))
    assert torch.equal(values > 0, image > 0)  # same geometry as the dense image


def test_config_errors():
    with pytest.raises(ConfigError, match="tactile must be one of"):
        _cfg(tactile="glove")
    with pytest.raises(ConfigError, match="chunk_size 8 is longer"):
        _cfg().check_episode_length(5)
    with pytest.raises(ConfigError, match="at least one image view"):
        _cfg(num_cameras=0, tactile="token")


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    from contactmimic.tactile.synth import SynthCfg, synth_dataset

    root = tmp_path_factory.mktemp("act") / "d"
    synth_dataset(root, 4, SynthCfg(seconds=1.2, render=False), seed=0)
    return root


@pytest.mark.slow
def test_tiny_training_beats_the_mean_action(tiny_dataset):
    from contactmimic.tactile.act_train import ChunkData, split_episodes, train_act
    from contactmimic.tactile.dataset import Dataset

    ds = Dataset.open(tiny_dataset)
    train_ids, test_ids = split_episodes(ds, 0.75, seed=0)  # 3 / 1 episodes of each task
    assert len(train_ids) == 12 and len(test_ids) == 4 and not set(train_ids) & set(test_ids)
    cfg = _cfg(num_cameras=0, image_size=(64, 96), chunk_size=8, tactile="image")
    train = ChunkData(ds, train_ids, cfg)
    test = ChunkData(ds, test_ids, cfg, state_norm=train.state_norm, action_norm=train.action_norm)
    _, curve = train_act(cfg, train, test, steps=400, batch_size=16, lr=3e-4, eval_every=100, seed=0)
    final = curve[-1]
    # measured: 0.079 against 0.177 for the mean action (raw units); the grip targets, which the
    # fingers' positions do not reveal, must be read from touch
    assert final["mae"] < 0.6 * final["mean_action_mae"], curve
    assert final["mae_normalized"] < 0.75 * final["mean_action_mae_normalized"], curve
    assert final["mae"] < curve[0]["mae"], curve


@pytest.mark.slow
def test_bench_act_reports_dense_and_sparse(tiny_dataset, tmp_path):
    import json

    from contactmimic.errors import ConfigError
    from contactmimic.tactile.bench import ActBenchCfg, run_act_bench

    both = ActBenchCfg(fusions=("image", "token"))
    assert [v for v, _, _ in both.variants] == ["dense", "sparse", "dense_token", "sparse_token"]
    with pytest.raises(ConfigError, match="camera"):  # the tiny dataset has none: token fusion needs one
        run_act_bench(tiny_dataset, tmp_path / "t", ActBenchCfg(steps=2, eval_every=1, fusions=("token",)))
    cfg = ActBenchCfg(steps=20, eval_every=10, seeds=(0, 1), train_fraction=0.75, d_model=32)
    result = run_act_bench(tiny_dataset, tmp_path / "r", cfg)
    summary = json.loads((tmp_path / "r/results.json").read_text())["summary"]
    assert summary.keys() == {"dense", "sparse"}
    assert len(result["runs"]) == 4 and all(len(r["curve"]) == 2 for r in result["runs"])
    for name in ("dense", "sparse"):
        mine = [r for r in result["runs"] if r["variant"] == name]
        maes = [r["final"]["mae"] for r in mine]
        entry = result["summary"][name]["mae"]
        # by hand: the mean over the two seeds, and the t interval with 1 dof (t = 12.706) of their spread
        half = 12.706 * abs(maes[0] - maes[1]) / 2
        assert entry["mean"] == pytest.approx(sum(maes) / 2)
        assert entry["ci95"] == pytest.approx([entry["mean"] - half, entry["mean"] + half], rel=1e-3)
        sil = [r["silhouette_task"] for r in mine]
        assert result["summary"][name]["silhouette_task"]["mean"] == pytest.approx(sum(sil) / 2)
        assert sil[0] != sil[1]  # each seed's own embedding, not one map copied
        for probe in ("probe_pressure", "probe_task"):  # held-out accuracies
            assert all(0.0 <= r[probe] <= 1.0 for r in mine)
            assert result["summary"][name][probe]["mean"] == pytest.approx(sum(r[probe] for r in mine) / 2)
        assert set(result["summary"][name]["mae_by_task"]) == {
            "Towel Strong",
            "Towel Weak",
            "Sponge Strong",
            "Sponge Weak",
        }
    # the variants differ only in how touch enters: same episodes per seed
    by_seed = {(r["variant"], r["seed"]): r["test_episodes"] for r in result["runs"]}
    assert by_seed[("dense", 0)] == by_seed[("sparse", 0)] and by_seed[("dense", 0)] != by_seed[("dense", 1)]
    report = (tmp_path / "r/report.md").read_text()
    assert "ACT-dense |" in report and "ACT-sparse |" in report and "probe pressure" in report
    # a rerun of the same benchmark continues: every finished (variant, seed) run is kept, nothing retrained
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "r/runs").iterdir()}
    again = run_act_bench(tiny_dataset, tmp_path / "r", cfg)
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "r/runs").iterdir()} == stamps and len(stamps) == 4
    assert again["summary"] == result["summary"]
    assert (tmp_path / "r/curves.png").is_file() and (tmp_path / "r/tsne.png").is_file()
