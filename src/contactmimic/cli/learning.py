"""CLI commands that train and judge policies: train, eval, export, eval-contact, bench train.

``train`` takes the real training config (``rl.configs.TrainCfg``) with its fields as flags, plus
the sim settings that the one route (``registry.make_env_cfg``) applies.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import tyro

from contactmimic.errors import ConfigError
from contactmimic.rl.configs import METHODS, TrainCfg


@dataclass(frozen=True)
class Train:
    """Train a policy with PPO (rsl_rl) on TASK; resume a run with --resume RUN_DIR (or a checkpoint)."""

    task: tyro.conf.Positional[str]
    """Task id (see `contactmimic list`)."""
    train: tyro.conf.OmitArgPrefixes[TrainCfg] = field(default_factory=TrainCfg)
    """The training config: the task's registered recipe, with these flags overriding its fields."""
    num_envs: int | None = None
    """Parallel worlds (default: the task's; a resumed run keeps its own)."""
    num_threads: int | None = None
    runs: str = "runs"
    """Root of the run directories."""
    resume: str | None = None
    set: tuple[str, ...] = ()
    """Task config overrides KEY=VALUE (JSON values), e.g. state_estimation=false for a deployable policy."""
    backend: str | None = None
    """Physics backend: 'cpu' (MuJoCo C engine, default) or 'warp' (MuJoCo Warp, the [gpu] extra)."""
    device: str | None = None
    """Device of the warp backend and of PPO: 'cuda', 'cuda:N' or 'cpu'."""
    gpus: int = 1
    """GPUs on this node: N > 1 re-runs this command under torchrun, one process per GPU (warp backend)."""


def train_defaults(args: list[str]) -> Train | None:
    """``train TASK ...`` starts from TASK's registered recipe (``rl.recipes``); flags override it."""
    from contactmimic import registry

    if not args or args[0].startswith("-") or args[0] not in registry.task_ids():
        return None  # no task yet, or a bad one: the handler names the valid ids
    return Train(task=args[0], train=registry.get_task(args[0]).recipe())


def run_train(cmd: Train, ctx) -> int:
    from contactmimic import registry
    from contactmimic.rl.distributed import current_rank, launch
    from contactmimic.runs.train import train

    if cmd.resume is None:
        registry.get_task(cmd.task)  # a clear error for a bad task id before anything is built
    overrides = registry.parse_overrides(cmd.set, flag="train: --set")
    if cmd.gpus < 1:
        raise ConfigError(f"train: --gpus must be >= 1, got {cmd.gpus}.")
    if cmd.gpus > 1 and not current_rank().distributed:
        return launch(list(ctx.argv), cmd.gpus)
    run_dir = train(
        cmd.task,
        cmd.train,
        num_envs=cmd.num_envs,
        num_threads=cmd.num_threads,
        runs_root=cmd.runs,
        resume=cmd.resume,
        task_overrides=overrides or None,
        backend=cmd.backend,
        device=cmd.device,
    )
    if run_dir is not None:  # rank 0 (or the only process)
        print(json.dumps({"run_dir": str(run_dir)}))
    return 0


@dataclass(frozen=True)
class Eval:
    """Roll out a checkpoint's policy and print episode statistics as JSON (also saved in the run)."""

    checkpoint: str
    episodes: int = 20
    num_envs: int = 16
    stochastic: bool = False
    """Sample actions instead of taking the mean."""
    task: str | None = None
    """Evaluate on another task than the one trained on (same observation and action shapes)."""


def run_eval(cmd: Eval, ctx) -> int:
    from contactmimic.atomic import write_json
    from contactmimic.runs.evaluate import evaluate

    result = evaluate(
        cmd.checkpoint, episodes=cmd.episodes, num_envs=cmd.num_envs, stochastic=cmd.stochastic, task=cmd.task
    )
    stem = Path(cmd.checkpoint).stem + ("_stochastic" if cmd.stochastic else "_mean")
    write_json(result, Path(cmd.checkpoint).parent / "eval" / f"{stem}.json", indent=2)
    print(json.dumps(result))
    return 0


@dataclass(frozen=True)
class Export:
    """Export a checkpoint's policy (history encoder included) with its metadata."""

    checkpoint: tyro.conf.Positional[str]
    onnx: bool = True
    out: str | None = None


def run_export(cmd: Export, ctx) -> int:
    from contactmimic.runs.export import export_onnx

    if not cmd.onnx:
        raise ConfigError("export: only --onnx is supported.")
    print(json.dumps({"onnx": str(export_onnx(cmd.checkpoint, cmd.out))}))
    return 0


@dataclass(frozen=True)
class EvalContact:
    """The contact-controllability protocol: each method's checkpoints under the 4 conditions (original
    or inflated keypoints x command on or off); writes results.json, report.md and a plot."""

    method: tuple[str, ...]
    """NAME=POLICY[,POLICY...] (one per training seed): checkpoints, exported .onnx files or shipped policy
    names, e.g. contactmimic=runs/a/model_99.pt or contactmimic=wipe_whiteboard."""
    episodes: int = 16
    out: str = "runs/contact_eval"
    conditions: tuple[str, ...] = ("original-on", "original-off", "inflated-on", "inflated-off")
    num_threads: int | None = None
    probes: bool = False
    """Also fit linear probes of every actor layer for each body's true contact."""
    video: bool = False
    """Also render the first method's policy with the command on (left) and off (right): on_off.mp4."""
    table: bool = False
    """Print a short markdown table of the results (else a JSON summary)."""
    start: str = "kicked"
    """The episodes' start: kicked (training's root pose and velocity noise) or still (mjlab's play mode:
    the joint noise only)."""
    lead_in_s: float | None = None
    """Hold each policy's clip at its first frame this long before it moves (a library motion's
    standing lead-in, motion.lead_in); default: as each policy was trained."""


def run_eval_contact(cmd: EvalContact, ctx) -> int:
    from contactmimic.eval.contact_eval import (
        evaluate_contact,
        render_on_off,
        save_results,
        summary_table,
        write_report,
    )
    from contactmimic.policies import resolve_policy

    methods = {}
    for item in cmd.method:
        name, eq, paths = item.partition("=")
        if not eq or not name or not paths:
            raise ConfigError(f"eval-contact: --method takes NAME=CHECKPOINT[,CHECKPOINT...], got {item!r}.")
        methods[name] = [str(resolve_policy(p)) for p in paths.split(",")]  # files or shipped names
    results = evaluate_contact(
        methods,
        episodes=cmd.episodes,
        conditions=cmd.conditions,
        num_threads=cmd.num_threads,
        probes=cmd.probes,
        start=cmd.start,
        lead_in_s=cmd.lead_in_s,
        progress=lambda m: print(f"done {m}", file=sys.stderr),
    )
    out = Path(cmd.out)
    save_results(results, out / "results.json")
    report = write_report(results, out)
    if cmd.video:
        render_on_off(next(iter(methods.values()))[0], out / "on_off.mp4", num_threads=cmd.num_threads, start=cmd.start)
    if cmd.table:
        print(summary_table(results))
        print(f"\nreport: {report}" + (f"; video (command on | off): {out / 'on_off.mp4'}" if cmd.video else ""))
        return 0
    summary = {f"{r['method']} {r['condition']}": r["metrics"]["contact_bodies"]["mean"] for r in results["results"]}
    print(json.dumps({"results": str(out / "results.json"), "report": str(report), "contacts_made": summary}, indent=1))
    return 0


@dataclass(frozen=True)
class BenchTrain:
    """Wall time per PPO iteration of each method on TASK, split into collection and update."""

    task: tyro.conf.Positional[str]
    num_envs: int = 64
    iterations: int = 2
    num_steps_per_env: int = 32
    methods: tuple[str, ...] = tuple(METHODS)
    num_threads: int | None = None


def run_bench_train(cmd: BenchTrain, ctx) -> int:
    from contactmimic.bench.train import bench_train

    print(
        json.dumps(
            bench_train(
                task=cmd.task,
                num_envs=cmd.num_envs,
                iterations=cmd.iterations,
                num_steps_per_env=cmd.num_steps_per_env,
                methods=cmd.methods,
                num_threads=cmd.num_threads,
            )
        )
    )
    return 0
