"""Learning curves of the DragMesh-2 policies (eval.curve): batching checkpoints one world each in
one env gives each its own episode; the summary's numbers by hand; the report's sections."""

from __future__ import annotations

import pytest

from contactmimic.eval.articulated import make_eval_env, run_episodes
from contactmimic.eval.curve import checkpoint_iterations, learning_curve, summarize_curve
from contactmimic.eval.report import STUDY_TARGETS, curve_table, target_lines


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two tiny trainings on the wide drawer, a checkpoint after each iteration."""
    from contactmimic.rl.configs import TrainCfg
    from contactmimic.runs.train import train

    root = tmp_path_factory.mktemp("curve")
    out = {}
    for seed in (0, 1):
        cfg = TrainCfg(method="state_only", iterations=2, num_steps_per_env=8, seed=seed, save_interval=1)
        out[("state_only", seed)] = train(
            "open-drawer_wide", cfg, num_envs=4, num_threads=1, run_dir=root / f"state_only_s{seed}"
        )
    return out


def test_batched_checkpoints_equal_one_env_each(runs):
    from contactmimic.rl.runner import actor_from_checkpoint

    rows = learning_curve("drawer_wide", runs, damping=2.0)
    assert [(r["seed"], r["iteration"]) for r in rows] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    for row in rows[1:3]:  # one of each seed, checked against its own env
        env = make_eval_env("drawer_wide", 2.0, 1, num_threads=1, grasp_noise=0.0)
        actor = actor_from_checkpoint(runs[("state_only", row["seed"])] / f"model_{row['iteration']}.pt", env)

        def policy(env, obs, stochastic, actor=actor):
            return actor(obs, stochastic_output=False)

        alone = run_episodes(env, policy, stochastic=False, seed=0)[0]
        env.close()
        assert row["length"] == alone.length and row["success_demo"] == alone.success_demo
        assert row["final_opening"] == pytest.approx(alone.final_opening, abs=1e-6)
        assert row["handle_force"] == pytest.approx(alone.handle_force, rel=1e-5)
    assert checkpoint_iterations(runs[("state_only", 0)]) == [0, 1]


def test_checkpoint_iterations_needs_a_checkpoint(tmp_path):
    from contactmimic.errors import ConfigError

    with pytest.raises(ConfigError, match="no model_"):
        checkpoint_iterations(tmp_path)


def _row(method, seed, obj, it, ok):
    return {"method": method, "seed": seed, "object": obj, "iteration": it, "success_demo": ok}


def test_summary_by_hand():
    # pica: (s0, a) fails then succeeds (learned), (s0, b) succeeds throughout, (s1, a) succeeds then
    # fails (lost), (s1, b) fails throughout: success by iteration 0.5 / 0.5, 2 of 4 decided at start
    rows = [
        _row("pica", 0, "a", 0, False),
        _row("pica", 0, "a", 10, True),
        _row("pica", 0, "b", 0, True),
        _row("pica", 0, "b", 10, True),
        _row("pica", 1, "a", 0, True),
        _row("pica", 1, "a", 10, False),
        _row("pica", 1, "b", 0, False),
        _row("pica", 1, "b", 10, False),
        _row("gru", 0, "a", 0, False),
        _row("gru", 0, "a", 5, False),
        _row("gru", 0, "a", 10, True),
    ]
    summary = summarize_curve(rows)
    assert summary["pica"] == {
        "success_by_iteration": {"0": 0.5, "10": 0.5},
        "decided_at_start": 0.5,
        "learned": 0.25,
        "lost": 0.25,
        "pairs": 4,
    }
    assert summary["gru"]["success_by_iteration"] == {"0": 0.0, "5": 0.0, "10": 1.0}
    assert summary["gru"]["decided_at_start"] == 0.0 and summary["gru"]["learned"] == 1.0
    table = curve_table({"curve": {"summary": summary}})
    assert "| it 0 | it 5 | it 10 |" in table and "| pica | 0.50 | - | 0.50 | 0.50 | 0.25 | 0.25 |" in table


def _by(mean, lo, hi):
    return {"success_demo": {"mean": mean, "ci95": [lo, hi], "n": 60}}


def test_target_lines_say_met_or_not():
    summary = {
        "pica": {
            "deterministic": {
                "by_damping": {"1.0": _by(0.9, 0.8, 1.0), "2.0": _by(0.5, 0.3, 0.7), "4.0": _by(0.2, 0.0, 0.4)}
            }
        },
        "state_only": {"deterministic": {"by_damping": {"4.0": _by(0.3, 0.1, 0.5)}}},
    }
    full = {
        "summary": summary,
        "damping_levels": [1.0, 2.0, 4.0],
        "objects": list("abcdefg"),
        "training": {"iterations": 150, "num_envs": 64, "num_steps_per_env": 32},
    }
    assert "orientation only" in target_lines(full | {"objects": ["a"]})[0]
    lines = target_lines(full)
    assert lines[0] == f"- x1: PICA 0.90 [0.80, 1.00] against the study's {STUDY_TARGETS[1.0]:.2f}: met."
    assert "not met" in lines[1] and "not met" in lines[2]
    assert lines[3].startswith("- PICA above state-only PPO at x4") and "**not met** (the CIs overlap)." in lines[3]
    assert target_lines({"summary": {"state_only": {}}, "damping_levels": [1.0]}) == []
