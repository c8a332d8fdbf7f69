"""Benchmark jobs run the same locally and on Ray: a tiny DragMesh-2 sweep on a local Ray instance
writes the results JSON a local run of the same jobs writes."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from contactmimic.bench.dragmesh import DragmeshCfg, run_dragmesh
from contactmimic.bench.jobs import JobsCfg, run_jobs
from contactmimic.errors import ConfigError


def _label(x: int) -> str:
    return f"job {x}"


def _fail(x: int) -> str:
    raise RuntimeError(f"job {x} failed")


def _pid(_: int) -> str:
    import os

    return str(os.getpid())


def test_local_jobs_run_and_failures_surface():
    assert sorted(run_jobs([(_label, 1), (_label, 2)], JobsCfg(workers=2), "t")) == ["job 1", "job 2"]
    for workers in (1, 2):
        with pytest.raises(RuntimeError, match="job 3 failed"):
            run_jobs([(_fail, 3)], JobsCfg(workers=workers), "t")
    import os

    assert run_jobs([(_pid, 1), (_pid, 2)], JobsCfg(workers=1), "t") == [str(os.getpid())] * 2  # in this process
    assert str(os.getpid()) not in run_jobs([(_pid, 1)], JobsCfg(workers=2), "t")  # in a worker


def _sleep_and_report(pid_file: str) -> str:
    import os
    import time

    Path(pid_file).write_text(str(os.getpid()))
    time.sleep(120)
    return "slept"


_PARENT = """
import sys
from contactmimic.bench.jobs import JobsCfg, run_jobs
from tests.test_jobs import _sleep_and_report
run_jobs([(_sleep_and_report, sys.argv[1]), (_sleep_and_report, sys.argv[1] + ".2")], JobsCfg(workers=2), "t")
"""


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by init) counts as gone
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().split(")")[-1].split()[0] == "Z")


def test_a_killed_benchmark_leaves_no_worker(tmp_path):
    """SIGKILL the parent of a local pool in the middle of a long job: its worker must end too,
    not go on writing into the run folder that a rerun resumes."""
    import os
    import signal
    import subprocess
    import sys
    import time

    pid_files = [tmp_path / "worker.pid", tmp_path / "worker.pid.2"]  # a pool of two (one runs in the parent)
    repo = Path(__file__).resolve().parents[1]
    parent = subprocess.Popen(
        [sys.executable, "-c", _PARENT, str(pid_files[0])], cwd=repo, env=os.environ | {"PYTHONPATH": str(repo)}
    )
    deadline = time.monotonic() + 60
    while not all(p.exists() and p.read_text() for p in pid_files) and time.monotonic() < deadline:
        time.sleep(0.1)
    workers = [int(p.read_text()) for p in pid_files]
    assert all(map(_alive, workers)) and parent.pid not in workers
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 30  # the worker polls its parent every second
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    for w in left:
        os.kill(w, signal.SIGKILL)
    assert not left, "a pool worker outlived its killed parent"


def test_bad_executor_is_named():
    with pytest.raises(ConfigError, match="'local', 'ray'"):
        JobsCfg(executor="slurm")
    with pytest.raises(ConfigError, match="'local', 'ray'"):
        DragmeshCfg(executor="dask")


@pytest.mark.slow
def test_ray_sweep_matches_local(tmp_path):
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    cfg = DragmeshCfg(
        objects=("drawer_wide",),
        methods=("state_only",),
        seeds=(0,),
        iterations=1,
        num_envs=4,
        num_steps_per_env=8,
        episodes=2,
        damping_levels=(1.0, 2.0),
        out=str(tmp_path / "ray"),
        video=False,
        curve=False,  # the curve's jobs run like the evaluation's; on Ray they only cost start-up time
        executor="ray",
    )
    run_dragmesh(cfg)
    on_ray = json.loads((tmp_path / "ray" / "results.json").read_text())
    assert {r["damping"] for r in on_ray["results"]} == {1.0, 2.0}
    assert {r["method"] for r in on_ray["results"]} == {"state_only", "parallel_jaw", "tracking", "adaptive"}
    # the same evaluation jobs run locally, on the policy Ray trained, give the same results
    shutil.copytree(tmp_path / "ray" / "train", tmp_path / "local" / "train")
    run_dragmesh(replace(cfg, out=str(tmp_path / "local"), executor="local", workers=2))
    local = json.loads((tmp_path / "local" / "results.json").read_text())
    assert local["results"] == on_ray["results"]


@pytest.mark.slow
def test_contactmimic_sweep_end_to_end_and_continues(tmp_path):
    """A tiny CONTACTMimic sweep: two variants trained, each evaluated under the four conditions,
    one results file and report; a rerun retrains and re-evaluates nothing."""
    from contactmimic.bench.contactmimic import ContactMimicCfg, run_contactmimic

    cfg = ContactMimicCfg(
        motion="sit_and_squat",
        variants=("contactmimic", "keypoint"),
        seeds=(0,),
        iterations=1,
        num_envs=4,
        num_steps_per_env=4,
        episodes=2,
        out=str(tmp_path / "cm"),
        workers=2,
        deployable=True,
    )
    written = run_contactmimic(cfg)
    from contactmimic.rl.runner import latest_checkpoint, load_checkpoint

    trained = load_checkpoint(latest_checkpoint(tmp_path / "cm" / "train" / "contactmimic_s0"))["run"]
    assert trained["task_overrides"] == {"state_estimation": False}  # the policies deploy
    results = json.loads(Path(written["results"]).read_text())
    assert set(results["methods"]) == {"contactmimic", "keypoint"}
    assert results["tasks"] == {"contactmimic": "motion-sit_and_squat", "keypoint": "motion-sit_and_squat-keypoint"}
    assert sorted((r["method"], r["condition"]) for r in results["results"]) == sorted(
        (m, c)
        for m in ("contactmimic", "keypoint")
        for c in ("original-on", "original-off", "inflated-on", "inflated-off")
    )
    assert Path(written["report"]).is_file()
    policies = sorted(p.name for p in (tmp_path / "cm" / "policies").glob("*.onnx"))
    assert policies == ["contactmimic_s0_it1.onnx", "keypoint_s0_it1.onnx"]  # what the tables scored, kept
    outputs = [
        *sorted((tmp_path / "cm").rglob("*.pt")),
        *sorted((tmp_path / "cm").rglob("*.onnx")),
        *sorted((tmp_path / "cm" / "eval").glob("*.json")),
    ]
    stamps = [p.stat().st_mtime_ns for p in outputs]
    run_contactmimic(cfg)
    assert [p.stat().st_mtime_ns for p in outputs] == stamps


def test_a_study_grown_by_a_seed_is_evaluated_again():
    """The sweep's evaluation of seed 0 alone is not read back as the evaluation of seeds 0-2."""
    from dataclasses import replace

    from contactmimic.bench.contactmimic import ContactMimicCfg, _eval_path

    one = ContactMimicCfg(motion="sit_and_squat", seeds=(0,), iterations=3000, out="runs/x")
    assert _eval_path(one, "contactmimic") == Path("runs/x/eval/contactmimic_it3000_s0.json")
    assert _eval_path(replace(one, seeds=(0, 1, 2)), "contactmimic").name == "contactmimic_it3000_s0-1-2.json"
    assert _eval_path(replace(one, start="still"), "noaug").name == "noaug_it3000_s0_still.json"


def test_variants_may_have_their_own_seeds_and_a_bad_entry_is_one_line():
    """A study grown unevenly (CONTACTMimic's seeds 0-1, the baselines' seed 0): each variant trains and is
    evaluated over its own seeds, so the results folder keeps every variant."""
    from contactmimic.bench.contactmimic import ContactMimicCfg, _eval_path

    cfg = ContactMimicCfg(motion="sit_and_squat", seeds=(0,), seeds_by_variant=("contactmimic=0,1",), iterations=3000)
    assert cfg.seeds_of("contactmimic") == (0, 1) and cfg.seeds_of("keypoint") == (0,)
    assert _eval_path(cfg, "contactmimic").name == "contactmimic_it3000_s0-1.json"
    assert _eval_path(cfg, "noaug").name == "noaug_it3000_s0.json"
    with pytest.raises(ConfigError, match=r"'kp=0' is not VARIANT=S,S,\.\.\. with VARIANT one of \['contactmimic'"):
        ContactMimicCfg(seeds_by_variant=("kp=0",))
    with pytest.raises(ConfigError, match="seeds are integers separated by commas"):
        ContactMimicCfg(seeds_by_variant=("noaug=0;1",))


def test_a_seed_whose_policy_is_on_disk_is_not_trained_again(tmp_path):
    """A study continued elsewhere with more seeds: the seed whose exported policy was restored is not
    retrained (the file is written only from a finished run); the others are."""
    from contactmimic.bench.contactmimic import ContactMimicCfg, _needs_training, policy_path

    cfg = ContactMimicCfg(motion="sit_and_squat", seeds=(0, 1), iterations=3000, out=str(tmp_path))
    policy_path(cfg, "noaug", 0).parent.mkdir(parents=True)
    policy_path(cfg, "noaug", 0).write_bytes(b"onnx")
    assert not _needs_training(cfg, "noaug", 0) and _needs_training(cfg, "noaug", 1)
    assert _needs_training(cfg, "keypoint", 0)


def test_range_success_reaches_the_training_and_bad_definitions_are_named(tmp_path):
    from dataclasses import asdict

    from contactmimic.bench.dragmesh import _train_job, preset, train_dir
    from contactmimic.rl.runner import latest_checkpoint, load_checkpoint

    with pytest.raises(ConfigError, match="success definition"):
        DragmeshCfg(success="half")
    assert preset("per_object_range").success == "range" and len(preset("per_object_methods").methods) == 5
    cfg = DragmeshCfg(
        objects=("drawer_wide",),
        methods=("state_only",),
        seeds=(0,),
        iterations=1,
        num_envs=4,
        num_steps_per_env=4,
        out=str(tmp_path / "range"),
        success="range",
    )
    _train_job(asdict(cfg), "drawer_wide", "state_only", 0)
    run = load_checkpoint(latest_checkpoint(train_dir(cfg, "drawer_wide", "state_only", 0)))["run"]
    assert run["task_overrides"] == {"success": "range"}


def test_a_study_committed_seed_by_seed_restores_its_finished_seeds(tmp_path):
    """A results folder whose evaluation covers keypoint-only's seed 1 and which also keeps
    CONTACTMimic's finished seed 0 (committed before its other seeds trained): restoring it puts both
    policies back, so neither retrains; a file of another iteration count or of a variant the sweep
    does not run stays where it is."""
    from dataclasses import asdict

    from contactmimic.bench.contactmimic import ContactMimicCfg, _needs_training, policy_path, restore
    from contactmimic.eval.contact_eval import RESULTS_FORMAT

    cfg = ContactMimicCfg(
        motion="sit_and_squat",
        variants=("contactmimic", "keypoint"),
        seeds=(0, 1, 2),
        iterations=3000,
        out=str(tmp_path / "out"),
        deployable=True,
    )
    folder = tmp_path / "committed"
    (folder / "policies").mkdir(parents=True)
    for name in ("keypoint_s1_it3000", "contactmimic_s0_it3000", "contactmimic_s1_it1000", "noaug_s0_it3000"):
        (folder / "policies" / f"{name}.onnx").write_bytes(name.encode())
    sweep = asdict(replace(cfg, variants=("keypoint",), seeds=(1,)))
    (folder / "results.json").write_text(
        json.dumps(
            {
                "format": RESULTS_FORMAT,
                "sweep": sweep,
                "tasks": {"keypoint": "motion-sit_and_squat-keypoint"},
                "methods": {"keypoint": ["runs/x/policies/keypoint_s1_it3000.onnx"]},
                "results": [],
                "probes": {},
            }
        )
    )
    assert restore(cfg, folder) == ["keypoint", "contactmimic_s0"]
    assert policy_path(cfg, "contactmimic", 0).read_bytes() == b"contactmimic_s0_it3000"
    assert not _needs_training(cfg, "contactmimic", 0) and not _needs_training(cfg, "keypoint", 1)
    assert _needs_training(cfg, "contactmimic", 1) and _needs_training(cfg, "keypoint", 0)
    assert not (tmp_path / "out" / "policies" / "noaug_s0_it3000.onnx").exists()
    assert restore(cfg, folder) == []  # nothing left to restore the second time
    with pytest.raises(ConfigError, match="symmetry=False, this sweep has True"):  # another study's folder
        restore(replace(cfg, symmetry=True), folder)
    with pytest.raises(ConfigError, match="learning_epochs=None, this sweep has 3"):
        restore(replace(cfg, learning_epochs=3), folder)


def test_the_sweeps_settings_reach_the_training_config():
    """``bench contactmimic``'s recipe settings land in the ``TrainCfg`` each job trains with (the recipe's
    own where a setting is left out)."""
    from contactmimic.bench.contactmimic import ContactMimicCfg, training_of

    cfg = ContactMimicCfg(motion="sit_and_squat", iterations=750, symmetry=True, mirror_loss=10.0, init_std=0.3)
    task, tcfg = training_of(cfg, "keypoint", 2)
    assert task == "motion-sit_and_squat-keypoint" and tcfg.num_learning_epochs == 5
    assert (tcfg.iterations, tcfg.seed, tcfg.init_std, tcfg.save_interval) == (750, 2, 0.3, 50)
    assert tcfg.symmetry and tcfg.mirror_loss == 10.0
    assert training_of(replace(cfg, learning_epochs=3), "contactmimic", 0)[1].num_learning_epochs == 3
