"""Benchmark jobs run the same locally and on Ray: a tiny DragMesh-2 sweep on a local Ray instance
writes the results JSON a local run of the same jobs writes."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import pytest

from contactmimic.bench.dragmesh import DragmeshCfg, run_dragmesh
from contactmimic.bench.jobs import JobsCfg, run_jobs
from contactmimic.errors import ConfigError


def _label(x: int) -> str:
    return f"job {x}"


def _fail(x: int) -> str:
    raise RuntimeError(f"job {x} failed")


def test_local_jobs_run_and_failures_surface():
    assert sorted(run_jobs([(_label, 1), (_label, 2)], JobsCfg(workers=2), "t")) == ["job 1", "job 2"]
    with pytest.raises(RuntimeError, match="job 3 failed"):
        run_jobs([(_fail, 3)], JobsCfg(workers=1), "t")


def test_bad_executor_is_named():
    with pytest.raises(ConfigError, match="'local', 'ray'"):
        JobsCfg(executor="slurm")
    with pytest.raises(ConfigError, match="'local', 'ray'"):
        DragmeshCfg(executor="dask")


@pytest.mark.slow
def test_ray_sweep_matches_local(tmp_path):
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    cfg = DragmeshCfg(objects=("drawer_wide",), methods=("state_only",), seeds=(0,), iterations=1, num_envs=4,
                      num_steps_per_env=8, episodes=2, damping_levels=(1.0, 2.0), out=str(tmp_path / "ray"),
                      video=False, executor="ray")
    run_dragmesh(cfg)
    on_ray = json.loads((tmp_path / "ray" / "results.json").read_text())
    assert {r["damping"] for r in on_ray["results"]} == {1.0, 2.0}
    assert {r["method"] for r in on_ray["results"]} == {"state_only", "parallel_jaw", "tracking"}
    # the same evaluation jobs run locally, on the policy Ray trained, give the same results
    shutil.copytree(tmp_path / "ray" / "train", tmp_path / "local" / "train")
    run_dragmesh(replace(cfg, out=str(tmp_path / "local"), executor="local", workers=2))
    local = json.loads((tmp_path / "local" / "results.json").read_text())
    assert local["results"] == on_ray["results"]
