"""CLI commands of ``bench``: performance benchmarks (``sim``, ``dataset``) and experiment sweeps
(``dragmesh``, ``contactmimic``, ``act``). The sweeps take their real configs (``DragmeshCfg`` through
its presets, ``ContactMimicCfg`` as it is) and continue an interrupted run when re-run.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import tyro

from contactmimic.bench.contactmimic import ContactMimicCfg
from contactmimic.errors import ConfigError


@dataclass(frozen=True)
class BenchSim:
    """Env steps/s of TASK against raw MuJoCo stepping of the same model, in one run."""

    task: tyro.conf.Positional[str]
    """Task id (see `contactmimic list`)."""
    num_envs: int = 64
    """Parallel worlds."""
    num_threads: int = 2
    """Threads stepping the worlds (for both the env and the raw baseline)."""
    steps: int = 300
    """Control steps per round."""
    rounds: int = 5
    """Interleaved measurement rounds; medians are reported."""
    mechanisms: bool = True
    """Also measure mujoco.rollout and a Python thread pool as stepping mechanisms (cpu backend)."""
    backend: str = "cpu"
    """Physics backend: 'cpu' (MuJoCo C engine) or 'warp' (MuJoCo Warp; the [gpu] extra)."""
    device: str = "cpu"
    """Device of the warp backend: 'cuda', 'cuda:N' or 'cpu' (Warp's CPU device, slow)."""
    json: bool = False
    """Print one JSON object (else a short summary)."""


def run_bench_sim(cmd: BenchSim, ctx) -> int:
    from contactmimic import registry
    from contactmimic.bench.sim import bench_sim

    if min(cmd.num_envs, cmd.num_threads, cmd.steps, cmd.rounds) < 1:
        raise ConfigError("bench sim: --num-envs, --num-threads, --steps and --rounds must all be >= 1.")
    registry.get_task(cmd.task)  # fail fast on a bad task id
    result = bench_sim(
        task=cmd.task,
        num_envs=cmd.num_envs,
        num_threads=cmd.num_threads,
        steps=cmd.steps,
        rounds=cmd.rounds,
        mechanisms=cmd.mechanisms,
        backend=cmd.backend,
        device=cmd.device,
    )
    if cmd.json:
        print(json.dumps(result))
    else:
        print(
            f"{cmd.task}: env {result['env_steps_per_s']:.0f} steps/s, raw {result['raw_steps_per_s']:.0f} "
            f"steps/s, ratio {result['ratio']:.3f}"
        )
    return 0


@dataclass(frozen=True)
class BenchDragmesh:
    """Train every method, evaluate with the baselines at damping x1/x2/x4, write JSON, report, video.
    Re-running the same command continues an interrupted run. Unset fields keep the preset's."""

    preset: str = "full"
    """'full' (7 objects x 7 methods x 3 seeds, 150 iterations), 'per_object' (the study's protocol
    for pica and state-only: best and last checkpoints, EMA at play), 'per_object_methods' (the same
    for the five other learned methods), 'per_object_range' (pica and state-only trained for the
    joint-range success) or 'demo' (make demo)."""
    objects: tuple[str, ...] | None = None
    methods: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    iterations: int | None = None
    num_envs: int | None = None
    episodes: int | None = None
    out: str | None = None
    workers: int | None = None
    over_all: bool | None = None
    """One policy per method and seed trained over all objects (open-all) instead of one per object."""
    executor: str | None = None
    """'local' processes (default) or 'ray' tasks (the [ray] extra; --ray-address to join a cluster)."""
    ray_address: str | None = None
    curve: bool | None = None
    """Run every saved checkpoint once per object (success by training iteration; default on)."""
    learned_std: bool | None = None
    """Learn sigma (from e^-2) instead of the reference's fixed e^-2."""
    checkpoints: tuple[str, ...] | None = None
    """Which checkpoint is evaluated: best (training return), last, or both."""
    ema: float | None = None
    """Also evaluate with EMA-smoothed actions at play (a_t = ema x policy + (1 - ema) a_(t-1))."""
    success: str | None = None
    """The success the policies train for: demo (half the expert's opening) or range (half the joint's range)."""
    units: bool | None = None
    """Train and evaluate each (object, method, seed) as one job with one small result file (units/),
    so the sweep can be committed unit by unit and continued elsewhere (the per_object_* presets' default)."""
    restore_from: str | None = None
    """A results folder with units/: its finished units are copied under --out first (needs units)."""


def run_bench_dragmesh(cmd: BenchDragmesh, ctx) -> int:
    from dataclasses import asdict

    from contactmimic.bench.dragmesh import preset, run_dragmesh

    overrides = {k: v for k, v in asdict(cmd).items() if k != "preset"}
    cfg = preset(cmd.preset, **overrides)
    written = run_dragmesh(cfg, command="contactmimic " + " ".join(ctx.argv))
    print(written.pop("table"))
    print(json.dumps(written))
    return 0


def run_bench_contactmimic(cmd: ContactMimicCfg, ctx) -> int:
    from contactmimic.bench.contactmimic import run_contactmimic

    print(json.dumps(run_contactmimic(cmd)))
    return 0


@dataclass(frozen=True)
class BenchTen:
    """The ten-motion study's summary table from each motion's ``contact_<motion>/results.json``: CONTACTMimic
    on vs off with CIs, terminations, MPJPE against keypoint-only, the no-augmentation ablation, the study's
    finding; a motion not yet run is listed as such."""

    results: str = "docs/results"
    """The folder holding ``contact_<motion>/`` (the ``bench contactmimic`` sweeps' results, one per motion)."""
    recipe: str | None = None
    """Read a later recipe's runs, ``contact_<motion>/<recipe>/results.json`` (e.g. ``envs256_sym``: 256 worlds
    with the mirror and its loss), instead of each motion's own ``results.json``."""
    out: str | None = None
    """Write the table here too (markdown, atomically)."""


def run_bench_ten(cmd: BenchTen, ctx) -> int:
    from contactmimic.atomic import replacing
    from contactmimic.bench.ten import ten_summary
    from contactmimic.motion.library import MOTIONS

    root = Path(cmd.results)
    if not root.is_dir():
        raise ConfigError(f"--results {cmd.results}: not a folder (it should hold contact_<motion>/results.json).")
    if cmd.recipe is not None and not any((root / f"contact_{m}" / cmd.recipe).is_dir() for m in MOTIONS):
        found = sorted({p.parent.name for m in MOTIONS for p in root.glob(f"contact_{m}/*/results.json")})
        raise ConfigError(
            f"--recipe {cmd.recipe}: no contact_<motion>/{cmd.recipe}/ under {root}; "
            f"the recipes there: {', '.join(found) or 'none'}."
        )
    _, table = ten_summary(root, list(MOTIONS), recipe=cmd.recipe)
    print(table, end="")
    if cmd.out:
        with replacing(cmd.out) as tmp:
            Path(tmp).write_text(table)
    return 0


@dataclass(frozen=True)
class BenchDataset:
    """Frames/s of the visual-tactile generator (with and without rendering) and of the reader, as JSON."""

    seconds: float = 2.0
    """Episode length for the generator without rendering (4 episodes: each task once)."""
    render_seconds: float = 1.0
    width: int = 848
    height: int = 480


def run_bench_dataset(cmd: BenchDataset, ctx) -> int:
    from contactmimic.bench.dataset import bench_dataset

    print(
        json.dumps(
            bench_dataset(seconds=cmd.seconds, render_seconds=cmd.render_seconds, width=cmd.width, height=cmd.height)
        )
    )
    return 0


@dataclass(frozen=True)
class BenchAct:
    """ACT-Dense against ACT-Sparse on a visual-tactile dataset: held-out action MAE, t-SNE silhouettes and
    linear probes of pressure and task from the tactile embedding."""

    dataset: tyro.conf.Positional[str]
    out: str = "runs/act"
    steps: int = 1000
    eval_every: int = 250
    seeds: tuple[int, ...] = (0, 1, 2)
    fusions: tuple[str, ...] = ("image",)
    """How touch enters ACT, each run beside the others: image (an extra view through the backbone),
    token (one transformer token), or both."""
    chunk_size: int | None = None
    """Actions per chunk (default: the configuration's, 8 on CPU)."""
    image_size: tuple[int, int] | None = None
    """Height and width the camera frames are resized to (default: the configuration's, 64 x 96 on CPU)."""
    study: bool = False
    """The study's full configuration (848 x 480, chunk 100, 100K steps: a GPU run) instead of the CPU one."""


def run_bench_act(cmd: BenchAct, ctx) -> int:
    from contactmimic.tactile.bench import CPU_CONFIG, STUDY_CONFIG, run_act_bench
    from contactmimic.tactile.dataset import Dataset

    Dataset.open(cmd.dataset)  # the dataset's problems first, before the run's settings
    base = STUDY_CONFIG if cmd.study else replace(CPU_CONFIG, steps=cmd.steps, eval_every=cmd.eval_every)
    sizes = {k: v for k, v in (("chunk_size", cmd.chunk_size), ("image_size", cmd.image_size)) if v is not None}
    result = run_act_bench(
        cmd.dataset, cmd.out, replace(base, seeds=tuple(cmd.seeds), fusions=tuple(cmd.fusions), **sizes)
    )
    print(json.dumps({"out": cmd.out, "summary": result["summary"]}))
    return 0
