"""The DragMesh-2 evaluation: statistics on synthetic outcomes, the report from a saved JSON, and the
two baselines opening a nominal drawer through the protocol's own episode runner."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from contactmimic.errors import ConfigError
from contactmimic.eval.articulated import (
    METRICS,
    Episode,
    make_eval_env,
    results_header,
    run_episodes,
    save_results,
    summarize,
    summarize_episodes,
)
from contactmimic.eval.report import _styles, robustness_table, study_table, write_report
from contactmimic.eval.stats import bootstrap_mean


def test_bootstrap_on_known_rates():
    rng = np.random.default_rng(0)
    # three seeds of 200 episodes at a true success rate of 0.7
    groups = [(rng.random(200) < 0.7).astype(float) for _ in range(3)]
    est = bootstrap_mean(groups, replicates=4000, seed=1)
    assert est.mean == pytest.approx(np.concatenate(groups).mean())
    assert est.low < 0.7 < est.high
    # the interval is about the binomial one, +-1.96 sqrt(p (1 - p) / n) = +-0.037 for n = 600
    assert 0.04 < est.high - est.low < 0.12
    # all successes: a point interval; one value: itself
    assert bootstrap_mean([[1.0] * 20, [1.0] * 20]).as_dict() == {"mean": 1.0, "ci95": [1.0, 1.0], "n": 40}
    assert bootstrap_mean([[0.25]]).mean == 0.25
    # seeds that disagree widen the interval beyond what pooled episodes suggest
    split = [[1.0] * 20, [0.0] * 20, [1.0] * 20]
    wide = bootstrap_mean(split, seed=2)
    assert wide.mean == pytest.approx(2 / 3) and wide.low == 0.0 and wide.high == 1.0


def _episodes(rate: float, n: int, rng) -> list[Episode]:
    return [
        Episode(
            success_demo=bool(rng.random() < rate),
            success_range=False,
            detached=False,
            final_opening=0.5,
            handle_force=3.0,
            saturation=0.01,
            length=300,
        )
        for _ in range(n)
    ]


def _synthetic_results() -> dict:
    rng = np.random.default_rng(0)
    rates = {("pica", 1.0): 0.9, ("pica", 4.0): 0.6, ("state_only", 1.0): 0.8, ("state_only", 4.0): 0.3}
    results = []
    for (method, damping), rate in rates.items():
        for obj in ("drawer_wide", "door_left"):
            for mode in ("deterministic", "stochastic"):
                by_seed = {str(s): [e.__dict__ for e in _episodes(rate, 100, rng)] for s in range(3)}
                groups = [[Episode(**e) for e in v] for v in by_seed.values()]
                results.append(
                    {
                        "method": method,
                        "object": obj,
                        "damping": damping,
                        "mode": mode,
                        "metrics": summarize_episodes(groups),
                        "episodes_by_seed": by_seed,
                    }
                )
    header = results_header(
        episodes=100,
        damping_levels=(1.0, 4.0),
        modes=("deterministic", "stochastic"),
        seeds={"pica": [0, 1, 2], "state_only": [0, 1, 2]},
        objects=["drawer_wide", "door_left"],
    )
    return header | {"results": results, "summary": summarize(results)}


def test_summary_recovers_known_rates_and_report_renders(tmp_path):
    data = _synthetic_results()
    summary = data["summary"]
    for (method, damping), rate in {("pica", 1.0): 0.9, ("pica", 4.0): 0.6, ("state_only", 4.0): 0.3}.items():
        est = summary[method]["deterministic"]["by_damping"][str(damping)]["success_demo"]
        assert est["mean"] == pytest.approx(rate, abs=0.05)
        assert est["ci95"][0] <= est["mean"] <= est["ci95"][1] and est["n"] == 600
    assert summary["pica"]["deterministic"]["worst_case_success_demo"] == pytest.approx(0.6, abs=0.05)
    assert set(data["results"][0]["metrics"]) == set(METRICS)
    path = save_results(data, tmp_path / "results.json")
    report = write_report(path, video="demo.mp4", command="contactmimic bench dragmesh --preset demo", wall_s=90)
    text = report.read_text()
    assert "| pica |" in text and "| state_only |" in text and "det x4" in text
    assert "![success_vs_damping](success_vs_damping.png)" in text and (tmp_path / "success_vs_damping.png").is_file()
    assert (tmp_path / "saturation_detachment.png").stat().st_size > 0
    assert "### drawer_wide" in text and "### door_left" in text
    assert study_table(json.loads(path.read_text())).count("\n") == 3  # header, rule, two methods
    pica_row = next(line for line in robustness_table(data).splitlines() if line.startswith("| pica |")).split(" | ")
    worst = summary["pica"]["deterministic"]["worst_case_success_demo"]
    assert pica_row[1] == f"{worst:.2f}" and pica_row[2] == "0.010 [0.010, 0.010]"  # every episode's saturation
    assert pica_row[3] == "0.00 [0.00, 0.00]" and pica_row[5] == "3"  # no detachment; 3 N in every episode
    assert pica_row[6] == "0.56 / ~0.45 / 0.43 |"  # the study's figures beside
    assert "## Robustness (deterministic)" in text and "clip0.99 is not the study's quantity" in text
    packed = tmp_path / "packed" / "results.json.gz"  # how the full run is kept in the repository
    packed.parent.mkdir()
    packed.write_bytes(gzip.compress(path.read_bytes()))
    again = write_report(packed).read_text()
    assert again.split("## Per object")[1] == text.split("## Per object")[1]
    assert study_table(data) in again and "Command:" not in again
    with pytest.raises(ConfigError, match="does not exist"):
        write_report(tmp_path / "missing.json")


def test_plot_styles_group_a_methods_variants():
    """Seven learned methods x three checkpoint variants plus baselines: a method's variants share
    colour and marker and differ by line style; different methods never share a colour."""
    learned = ["pica", "gru", "state_only", "flat_history", "transformer", "gla_no_pica", "pica_no_gla"]
    methods = [m + v for m in learned for v in ("", "_ema", "_last")] + ["adaptive", "parallel_jaw", "tracking"]
    styles = _styles(methods)
    for m in learned:
        assert styles[m]["color"] == styles[m + "_ema"]["color"] == styles[m + "_last"]["color"]
        assert styles[m]["marker"] == styles[m + "_last"]["marker"]
        assert len({styles[m + v]["linestyle"] for v in ("", "_ema", "_last")}) == 3
    bases = [*learned, "adaptive", "parallel_jaw", "tracking"]
    assert len({styles[b]["color"] for b in bases}) == len(bases)


@pytest.mark.parametrize("baseline", ["parallel_jaw", "tracking"])
def test_baselines_open_a_nominal_drawer(baseline):
    from contactmimic.assets.articulated.library import resolve_object
    from contactmimic.baselines import ParallelJaw, TrajectoryTracking
    from contactmimic.tasks.articulated.demo import grasp_and_demo

    key, spec, info = resolve_object("drawer_wide")
    grasp, demo = grasp_and_demo(key, lambda: (spec, info))
    env = make_eval_env("drawer_wide", 1.0, episodes=2, num_threads=1)
    policy = ParallelJaw(env, grasp, info.handle_site) if baseline == "parallel_jaw" else TrajectoryTracking(env, demo)
    episodes = run_episodes(env, policy, stochastic=False, seed=0)
    env.close()
    assert all(e.success_demo and e.success_range and not e.detached for e in episodes)
    # ended at the stricter threshold: half the drawer's range, 0.252 m of the demo's 0.454 m
    assert all(e.final_opening == pytest.approx(0.252 / 0.454, abs=0.01) and e.handle_force > 0.5 for e in episodes)
    assert all(e.length < 300 for e in episodes)  # they end at success (the stricter definition)


def test_damping_calibration_criterion():
    """The nominal damping's two-sided criterion (objects.py, eval/calibration.py): the open-loop
    replay succeeds on >= 90 % of the seven objects at x1 and <= 50 % at x4, the adaptive scripted
    controller on >= 6 of 7 at x4; and S is the smallest power of two that passes: at S / 2 (whose
    x4 is our x2) the replay still opens more than half."""
    from contactmimic.assets.articulated.objects import DAMPING_CALIBRATION
    from contactmimic.eval.calibration import calibration_row, passes

    row = calibration_row(
        DAMPING_CALIBRATION, cells=(("replay", 1.0), ("replay", 2.0), ("replay", 4.0), ("adaptive", 4.0))
    )
    rate = {k: sum(v.values()) / len(v) for k, v in row.items()}
    assert passes(row), row
    assert rate["replay_x2"] > 0.5, row  # S / 2 fails side (a)
    assert rate["replay_x4"] < rate["adaptive_x4"], row  # adapting wins where the replay fails


@pytest.mark.slow
def test_bench_dragmesh_end_to_end_and_continues(tmp_path):
    """A tiny full pipeline: train, evaluate with baselines, results, report; a second run skips
    every finished job and rebuilds the same results."""
    from dataclasses import replace

    from contactmimic.bench.dragmesh import DragmeshCfg, run_dragmesh

    cfg = DragmeshCfg(
        objects=("drawer_wide",),
        methods=("state_only",),
        seeds=(0,),
        iterations=2,
        num_envs=8,
        num_steps_per_env=16,
        episodes=4,
        damping_levels=(1.0, 4.0),
        out=str(tmp_path / "dm"),
        workers=2,
        video=False,
        checkpoints=("best", "last"),
        ema=0.5,
    )
    written = run_dragmesh(cfg)
    results = json.loads((tmp_path / "dm" / "results.json").read_text())
    assert set(results["summary"]) == {
        "state_only",
        "state_only_last",
        "state_only_ema",
        "parallel_jaw",
        "tracking",
        "adaptive",
    }
    assert results["seeds"]["state_only_ema"] == [0]
    assert set(results["summary"]["state_only"]) == {"deterministic", "stochastic"}
    assert set(results["summary"]["tracking"]) == {"deterministic"}  # baselines do not sample
    assert results["summary"]["tracking"]["deterministic"]["by_damping"]["1.0"]["success_demo"]["mean"] == 1.0
    assert "| state_only |" in written["table"] and (tmp_path / "dm" / "report.md").is_file()
    curve = results["curve"]  # every checkpoint (one per iteration here) once on the drawer
    assert [(r["method"], r["iteration"]) for r in curve["rows"]] == [("state_only", 0), ("state_only", 1)]
    assert curve["summary"]["state_only"]["pairs"] == 1
    text = (tmp_path / "dm" / "report.md").read_text()
    assert "## Learning curves" in text and (tmp_path / "dm" / "success_by_iteration.png").is_file()
    outputs = sorted(p for p in (tmp_path / "dm").rglob("*") if p.suffix in (".pt", ".json") and p.parent.name != "dm")
    stamps = [p.stat().st_mtime_ns for p in outputs]
    again = run_dragmesh(cfg)
    assert [p.stat().st_mtime_ns for p in outputs] == stamps  # nothing retrained or re-evaluated
    assert json.loads(Path(again["results"]).read_text())["results"] == results["results"]
    # one policy over several objects (open-all restricted to the benchmark's objects)
    both = replace(
        cfg,
        objects=("drawer_wide", "door_left"),
        over_all=True,
        out=str(tmp_path / "all"),
        baselines=(),
        damping_levels=(1.0,),
        num_envs=4,
    )
    run_dragmesh(both)
    assert [p.name for p in (tmp_path / "all" / "train").iterdir()] == ["all"]
    merged = json.loads((tmp_path / "all" / "results.json").read_text())
    assert {r["object"] for r in merged["results"]} == {"drawer_wide", "door_left"}
