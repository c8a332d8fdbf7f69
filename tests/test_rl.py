"""Learning: GLA against its recurrence, causal encoders, PICA's losses by hand, runs that resume,
refuse bad checkpoints, reproduce with a seed, and export to ONNX that matches torch."""

from __future__ import annotations

import contextlib
import io
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from contactmimic.errors import ConfigError
from contactmimic.rl.configs import METHODS, TrainCfg
from contactmimic.rl.encoders import build_encoder
from contactmimic.rl.gla import GatedLinearAttention, gla_chunked, gla_recurrent
from contactmimic.rl.pica import PicaCfg, bound_loss, pica_losses, warmup_weight
from contactmimic.rl.runner import latest_checkpoint, load_checkpoint
from contactmimic.runs.train import policy_from_checkpoint, train


def _gla_inputs(t: int, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    shape = (2, 3, t, 8)
    q, k, v = (torch.randn(shape, generator=gen, dtype=torch.float64, requires_grad=True) for _ in range(3))
    # strong and weak gates alike: log alpha spans [-6, -0.01]
    log_alpha = (-torch.rand(shape, generator=gen, dtype=torch.float64) * 6 - 0.01).requires_grad_(True)
    return q, k, v, log_alpha


@pytest.mark.parametrize(("t", "chunk"), [(16, None), (16, 4), (16, 16), (37, 8), (37, 5)])
def test_gla_chunked_matches_the_recurrence_forward_and_backward(t, chunk):
    q, k, v, g = _gla_inputs(t)
    ref, _ = gla_recurrent(q, k, v, g)
    out = gla_chunked(q, k, v, g, chunk)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=1e-5)
    weights = torch.randn_like(ref)
    grads_ref = torch.autograd.grad((ref * weights).sum(), (q, k, v, g))
    grads = torch.autograd.grad((out * weights).sum(), (q, k, v, g))
    for a, b in zip(grads, grads_ref, strict=True):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)


def test_gla_layer_in_float32_matches_float64_and_handles_long_sequences():
    torch.manual_seed(0)
    layer = GatedLinearAttention(d_model=64, num_heads=4, chunk_size=16)
    x = torch.randn(3, 40, 64)  # longer than K = 16 and than one chunk
    out32 = layer(x)
    out64 = layer.double()(x.double())
    torch.testing.assert_close(out32.double(), out64, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("kind", ["gru", "transformer", "gla"])
def test_encoders_are_causal(kind):
    torch.manual_seed(0)
    encoder = build_encoder(kind, 16, 102)
    history = torch.randn(4, 16, 102)
    changed = history.clone()
    changed[:, 9:] = torch.randn(4, 7, 102) * 5  # steps after t = 8
    with torch.no_grad():
        a, b = encoder.per_step(history), encoder.per_step(changed)
    torch.testing.assert_close(a[:, :9], b[:, :9], atol=1e-6, rtol=1e-5)
    assert (a[:, 9:] - b[:, 9:]).abs().max() > 1e-3  # and later steps do see the change
    # the feature the policy uses is the last step's
    torch.testing.assert_close(encoder(history), a[:, -1], atol=1e-6, rtol=1e-5)


def test_pica_losses_by_hand():
    cfg = PicaCfg()
    target = torch.tensor([[0.1, 0.05, 0.0, 0.2], [0.3, 0.02, 1.0, 0.4], [-0.1, 0.08, 0.0, 0.0]])
    pred = torch.tensor([[0.0, 0.5, 2.0, 0.1], [1.0, -0.5, -1.0, 0.2], [0.5, 0.0, 0.0, -0.3]])
    losses = pica_losses(pred, target, cfg)
    # BCE on the raw 0/1 detachment target: mean of -log sigmoid(-2), -log sigmoid(-1), -log sigmoid(0)
    sig = lambda x: 1 / (1 + math.exp(-x))  # noqa: E731
    bce = -(math.log(1 - sig(2.0)) + math.log(sig(-1.0)) + math.log(1 - sig(0.0))) / 3
    assert float(losses["detached"]) == pytest.approx(bce, rel=1e-6)
    # gated MSE of z-scored targets over rows 0 and 2 only (row 1 is detached)
    col = target[:, 0]
    z = (col - col.mean()) / col.std(unbiased=False)
    expected = ((pred[0, 0] - z[0]) ** 2 + (pred[2, 0] - z[2]) ** 2) / 2
    assert float(losses["joint_response"]) == pytest.approx(float(expected), rel=1e-5)
    # the reference compromise: z-scored MSE on all four, the detachment column included, no gating
    ref = pica_losses(pred, target, PicaCfg(mode="zscore"))
    det = target[:, 2]
    zd = (det - det.mean()) / det.std(unbiased=False)
    assert float(ref["detached"]) == pytest.approx(float(((pred[:, 2] - zd) ** 2).mean()), rel=1e-5)
    # bound: zero inside the threshold, squared excess beyond it
    assert float(bound_loss(torch.tensor([[0.5, -0.9, 0.89]]), 0.9)) == 0.0
    assert float(bound_loss(torch.tensor([[0.95, -1.0, 0.5]]), 0.9)) == pytest.approx((0.05**2 + 0.1**2) / 3)
    # warm-up: 0 up to iteration 10, linear to 0.01 at 40, flat after
    assert [warmup_weight(i, cfg) for i in (0, 10, 25, 40, 100)] == pytest.approx([0, 0, 0.005, 0.01, 0.01])
    with pytest.raises(ConfigError, match="mode"):
        PicaCfg(mode="mse")


def _quiet_train(*args, **kwargs) -> Path:
    with contextlib.redirect_stdout(io.StringIO()):
        return train(*args, **kwargs)


def test_same_seed_same_first_iterations(tmp_path):
    cfg = TrainCfg(method="pica", iterations=2, num_steps_per_env=8, seed=3)
    runs = [_quiet_train("press", cfg, num_envs=8, num_threads=1, runs_root=tmp_path / f"r{i}") for i in range(2)]
    a, b = (load_checkpoint(latest_checkpoint(r)) for r in runs)
    for key, value in a["actor_state_dict"].items():
        torch.testing.assert_close(value, b["actor_state_dict"][key], msg=key)
    other = _quiet_train(
        "press",
        TrainCfg(method="pica", iterations=2, num_steps_per_env=8, seed=4),
        num_envs=8,
        num_threads=1,
        runs_root=tmp_path / "r2",
    )
    c = load_checkpoint(latest_checkpoint(other))
    assert any(not torch.equal(v, c["actor_state_dict"][k]) for k, v in a["actor_state_dict"].items())


def test_killed_run_resumes_and_bad_checkpoints_are_refused(tmp_path):
    runs = tmp_path / "runs"
    cmd = [
        sys.executable,
        "-m",
        "contactmimic.cli",
        "train",
        "press",
        "--method",
        "gla_no_pica",
        "--iterations",
        "500",
        "--num-envs",
        "8",
        "--num-steps-per-env",
        "8",
        "--save-interval",
        "1",
        "--num-threads",
        "1",
        "--runs",
        str(runs),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not list(runs.glob("press/*/model_3.pt")):
            time.sleep(0.2)
    finally:
        proc.kill()
        proc.wait()
    run_dir = next(runs.glob("press/*"))
    last = latest_checkpoint(run_dir)
    killed_at = load_checkpoint(last)
    assert killed_at["iter"] >= 3  # the last complete checkpoint loads (a kill mid-write leaves only a temp file)
    steps_before = max(s["step"] for s in killed_at["optimizer_state_dict"]["state"].values())
    target = int(killed_at["iter"]) + 3
    _quiet_train("press", TrainCfg(method="gla_no_pica", iterations=target + 1), num_threads=1, resume=run_dir)
    resumed = load_checkpoint(latest_checkpoint(run_dir))
    assert resumed["iter"] == target  # the count went on from the checkpoint, iterations 0..target done
    assert not list(run_dir.glob("*.tmp"))  # the resume removed what the kill left mid-write
    steps_after = max(s["step"] for s in resumed["optimizer_state_dict"]["state"].values())
    assert steps_after > steps_before  # Adam's state was restored, not restarted
    # a partial (truncated) and a foreign checkpoint are refused, saying so
    partial = tmp_path / "partial.pt"
    partial.write_bytes(last.read_bytes()[: last.stat().st_size // 2])
    with pytest.raises(ConfigError, match="corrupt or partial"):
        load_checkpoint(partial)
    foreign = tmp_path / "foreign.pt"
    torch.save({"model": 1}, foreign)
    with pytest.raises(ConfigError, match="not a contactmimic"):
        load_checkpoint(foreign)
    with pytest.raises(ConfigError, match="does not exist"):
        load_checkpoint(tmp_path / "nope.pt")


@pytest.mark.parametrize("method", ["pica", "state_only", "transformer"])
def test_onnx_export_matches_torch(tmp_path, method):
    import onnx
    import onnxruntime as ort

    from contactmimic.cli import main

    run = _quiet_train(
        "press",
        TrainCfg(method=method, iterations=1, num_steps_per_env=8),
        num_envs=8,
        num_threads=1,
        runs_root=tmp_path,
    )
    ckpt = latest_checkpoint(run)
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["export", str(ckpt), "--onnx", "--out", str(tmp_path / "policy.onnx")]) == 0
    model = onnx.load(tmp_path / "policy.onnx")
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["joint_names"] == '["shoulder", "elbow"]' and meta["control_dt"] == "0.02"
    session = ort.InferenceSession(str(tmp_path / "policy.onnx"))
    with contextlib.redirect_stdout(io.StringIO()):
        env, runner, _ = policy_from_checkpoint(ckpt, num_envs=4)
    policy = runner.alg.get_policy()
    runner.alg.eval_mode()
    obs = env.get_observations()
    for _ in range(3):
        obs, *_ = env.step(torch.rand(4, 2) * 2 - 1)
    with torch.no_grad():
        expected = policy(obs).numpy()
    state = torch.cat([obs[g] for g in policy.obs_groups], dim=-1).numpy()
    feeds = {"state": state}
    if METHODS[method][0] != "none":
        feeds["history"] = obs["history"].numpy()
    got = np.concatenate([session.run(None, {k: v[i : i + 1] for k, v in feeds.items()})[0] for i in range(4)])
    np.testing.assert_allclose(got, expected, atol=1e-5, rtol=1e-4)
    env.close()


def test_train_rejects_bad_method():
    with pytest.raises(ConfigError, match="pica"):
        TrainCfg(method="ppo")


def test_importer_and_onnx_runtime_share_a_process(tmp_path):
    """coacd before onnxruntime crashes the pinned versions; the importer loads them in the safe order."""
    code = (
        "import sys; sys.path.insert(0, '.')\n"
        "from pathlib import Path\n"
        "from tests.partnet_fixture import write_partnet_folder\n"
        "from contactmimic.assets.articulated.urdf import import_partnet\n"
        f"root = Path({str(tmp_path)!r})\n"
        "import_partnet(write_partnet_folder(root / 'cab'), joint='joint_0', handle='link_1', out=root / 'o',"
        " cache=str(root / 'cache'))\n"
        "import onnxruntime\n"
        "print('ok', onnxruntime.__version__)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=Path(__file__).parents[1]
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().startswith("ok")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["state_only", "pica"])
def test_ppo_learns_the_press_task(method, tmp_path):
    """Tiny training that must learn: 30 PPO iterations on 32 press worlds (about a minute each)."""
    import statistics

    from contactmimic.runs.train import build

    cfg = TrainCfg(method=method, num_steps_per_env=24, learning_rate=1e-3, fixed_std=None, seed=1)
    with contextlib.redirect_stdout(io.StringIO()):
        env, runner = build("press", cfg, num_envs=32, num_threads=1, log_dir=tmp_path)
    means = []
    for _ in range(30):
        with contextlib.redirect_stdout(io.StringIO()):
            runner.learn(1)
        runner.current_learning_iteration += 1
        means.append(statistics.mean(runner.logger.rewbuffer))
    env.close()
    first, last = statistics.mean(means[:3]), statistics.mean(means[-3:])
    assert last > first + 0.8, (first, last)  # mean episode reward rose from ~0.1 to well above 1 in trials


def test_gla_last_token_path_equals_the_full_sequence():
    torch.manual_seed(0)
    layer = GatedLinearAttention(d_model=64, num_heads=4, chunk_size=16).double()
    x = torch.randn(5, 16, 64, dtype=torch.float64)
    torch.testing.assert_close(layer.forward_last(x), layer(x)[:, -1], atol=1e-10, rtol=1e-9)
    encoder = build_encoder("gla", 16, 102).double()
    h = torch.randn(5, 16, 102, dtype=torch.float64)
    torch.testing.assert_close(encoder(h), encoder.per_step(h)[:, -1], atol=1e-10, rtol=1e-9)


def test_pica_gradient_hooks_equal_the_summed_loss():
    """PicaPPO's hooked gradients equal those of L_ppo + lambda L_pica + beta L_bound by autograd."""
    from contactmimic.rl.pica import PicaPPO

    with contextlib.redirect_stdout(io.StringIO()):
        from contactmimic.runs.train import build

        env, runner = build("press", TrainCfg(method="pica", num_steps_per_env=4), num_envs=6, num_threads=1)
    alg = runner.alg
    assert isinstance(alg, PicaPPO)
    alg.iteration = 25  # mid warm-up: lambda = 0.005
    obs = env.get_observations()
    actor = alg.actor

    def ppo_like_loss():
        actions = actor(obs, stochastic_output=True)
        return (actions.detach() * actor.distribution.mean).sum() * 0.1 + actor.distribution.mean.square().sum()

    torch.manual_seed(0)
    loss = ppo_like_loss()
    alg.optimizer.zero_grad()  # the hook point PPO.update uses
    loss.backward()
    hooked = {n: p.grad.clone() for n, p in actor.named_parameters() if p.grad is not None}
    torch.manual_seed(0)
    loss = ppo_like_loss()
    extra, _ = alg.aux_loss(actor.last_latent, actor.distribution.mean)
    for p in actor.parameters():
        p.grad = None
    (loss + extra).backward()
    for name, p in actor.named_parameters():
        if p.grad is not None:
            torch.testing.assert_close(hooked[name], p.grad, atol=1e-6, rtol=1e-5, msg=name)
    assert any("aux_head" in n for n in hooked)
    env.close()


def test_fla_kernel_agrees_with_the_torch_path():
    """Only where flash-linear-attention and CUDA are both present."""
    pytest.importorskip("fla")
    if not torch.cuda.is_available():
        pytest.skip("flash-linear-attention needs CUDA")
    torch.manual_seed(0)
    layer = GatedLinearAttention(d_model=64, num_heads=4).cuda()
    x = torch.randn(8, 16, 64, device="cuda")
    q, k, v = layer._heads(layer.q_proj(x)), layer._heads(layer.k_proj(x)), layer._heads(layer.v_proj(x))
    g = layer._heads(torch.nn.functional.logsigmoid(layer.gate_proj(x)) / 16.0)
    torch.testing.assert_close(layer.mix(q, k, v, g), gla_chunked(q, k, v, g, 16), atol=1e-3, rtol=1e-3)


def test_cli_train_then_eval(tmp_path, capsys):
    import json

    from contactmimic.cli import main

    assert (
        main(
            [
                "train",
                "press",
                "--method",
                "state_only",
                "--iterations",
                "2",
                "--num-envs",
                "8",
                "--num-steps-per-env",
                "8",
                "--num-threads",
                "1",
                "--runs",
                str(tmp_path),
            ]
        )
        == 0
    )
    run_dir = Path(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["run_dir"])
    config = json.loads((run_dir / "config.json").read_text())
    assert config["task"] == "press" and config["train_cfg"]["method"] == "state_only"
    assert "commit" in json.loads((run_dir / "git.json").read_text())
    assert list(run_dir.glob("events.out.tfevents.*"))
    ckpt = latest_checkpoint(run_dir)
    assert main(["eval", "--checkpoint", str(ckpt), "--episodes", "4", "--num-envs", "4"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["episodes"] == 4 and "rate_time_out" in result and result["mujoco_version"]
    assert (run_dir / "eval" / f"{ckpt.stem}_mean.json").is_file()
    assert main(["train", "press", "--method", "nope", "--runs", str(tmp_path)]) == 2
    assert "pica" in capsys.readouterr().err
