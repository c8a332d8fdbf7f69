"""The DragMesh-2 benchmark: train every learning method, evaluate them with the baselines over
damping x1/x2/x4 (deterministic and stochastic), write the results JSON, the report and a video.

Jobs are independent (training runs, then one evaluation job per object and damping level), run up
to ``workers`` at a time in local processes, each on one physics thread, or as tasks on a Ray
cluster (``executor='ray'``; see ``bench.jobs``). Every job writes its output
atomically to a fixed place under ``out`` and is skipped when that output exists, so an interrupted
run (Ctrl-C) keeps what it finished and continues where it stopped when started again; an
interrupted training resumes from its last checkpoint.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS
from contactmimic.atomic import write_json
from contactmimic.bench.jobs import JobsCfg, check_executor, run_jobs
from contactmimic.errors import check, unknown_name
from contactmimic.rl.configs import METHODS

log = logging.getLogger(__name__)
LEARNED = tuple(METHODS)
BASELINES = ("parallel_jaw", "tracking", "adaptive")
ALL_OBJECTS = tuple(DEFAULT_OBJECTS)
CHECKPOINTS = ("best", "last")


@dataclass(frozen=True)
class DragmeshCfg:
    objects: tuple[str, ...] = ALL_OBJECTS
    methods: tuple[str, ...] = LEARNED
    baselines: tuple[str, ...] = BASELINES
    seeds: tuple[int, ...] = (0, 1, 2)
    iterations: int = 150
    num_envs: int = 64
    num_steps_per_env: int = 32
    episodes: int = 20
    damping_levels: tuple[float, ...] = (1.0, 2.0, 4.0)
    out: str = "runs/dragmesh"
    workers: int = 0
    """Parallel local jobs (0: the core count)."""
    executor: str = "local"
    """Where jobs run: 'local' processes or 'ray' tasks (``bench.jobs``)."""
    ray_address: str | None = None
    """Ray cluster address for ``executor='ray'`` (None: a local Ray instance)."""
    video: bool = True
    over_all: bool = False
    """Train one policy per method and seed over all the objects (``open-all``, worlds split evenly)
    instead of one per object: 7x fewer trainings; every object is evaluated with that policy."""
    curve: bool = True
    """Also run every saved checkpoint once per object (deterministic, nominal damping; ``eval.curve``):
    success by training iteration, and whether training changed the initialization's outcome."""
    learned_std: bool = False
    """Learn the Gaussian's sigma (from the reference's e^-2) instead of holding it at e^-2."""
    checkpoints: tuple[str, ...] = ("last",)
    """Which checkpoint of each training is evaluated: ``best`` (highest training return, as the
    reference), ``last``, or both; with both, the last is reported as ``<method>_last``."""
    ema: float | None = None
    """Also evaluate the (first-listed) checkpoint with EMA-smoothed actions at play,
    a_t = ema x policy_t + (1 - ema) a_(t-1), reported as ``<method>_ema``."""
    units: bool = False
    """Per object only: run each (object, method, seed) as one job that trains and then evaluates that
    policy on its object at every damping (and its learning curve), writing one small
    ``units/<object>/<method>_s<seed>.json.gz``; each baseline is a unit per object too. A finished
    unit needs no training run on disk, so a results folder that keeps ``units/`` lets a sweep too
    long for one machine continue on another (``restore_from``) and be committed seed by seed. The
    numbers are the grouped evaluation's: the episodes are seeded per training seed (1000 + seed) and
    the curve's worlds are independent."""
    restore_from: str | None = None
    """A results folder with ``units/`` (see ``units``): its finished units are copied under ``out``
    first, where missing."""
    success: str = "demo"
    """The success the policies are trained to reach (``tasks.articulated.config.SUCCESS_DEFINITIONS``):
    ``demo`` (half the expert's opening, the reference code's) or ``range`` (half the joint's range,
    the study's text). The evaluation reports both readings either way."""

    def __post_init__(self) -> None:
        for m in self.methods:
            if m not in LEARNED:
                raise unknown_name("learning method", m, LEARNED)
        for b in self.baselines:
            if b not in BASELINES:
                raise unknown_name("baseline", b, BASELINES)
        check_executor(self.executor)
        for c in self.checkpoints:
            if c not in CHECKPOINTS:
                raise unknown_name("checkpoint choice", c, CHECKPOINTS)
        check(len(self.checkpoints) >= 1, "checkpoints must name at least one of 'best', 'last'.")
        check(self.ema is None or 0 < self.ema <= 1, f"ema must be in (0, 1], got {self.ema}.")
        from contactmimic.tasks.articulated.config import SUCCESS_DEFINITIONS

        if self.success not in SUCCESS_DEFINITIONS:
            raise unknown_name("success definition", self.success, SUCCESS_DEFINITIONS)
        check(
            self.iterations >= 1 and self.episodes >= 1 and self.num_envs >= 1 and len(self.seeds) >= 1,
            "iterations, episodes, num_envs and seeds must be positive.",
        )
        check(not (self.units and self.over_all), "units are per object: they cannot be used with over_all.")
        check(self.restore_from is None or self.units, "restore_from restores units: set units too.")


PRESETS = {
    "full": DragmeshCfg(),
    "per_object": DragmeshCfg(
        methods=("pica", "state_only"), out="runs/dragmesh_per_object", checkpoints=("best", "last"), ema=0.5
    ),
    # the third pass: the study's five other learned rows per object, and PICA and state-only
    # trained for the joint-range success; each beside ``per_object``'s committed results
    # (units: 105 and 42 trainings, more than one machine's session; each finished one is committed)
    "per_object_methods": DragmeshCfg(
        methods=("flat_history", "gru", "transformer", "gla_no_pica", "pica_no_gla"),
        baselines=(),
        out="runs/dragmesh_per_object_methods",
        checkpoints=("best", "last"),
        ema=0.5,
        units=True,
    ),
    "per_object_range": DragmeshCfg(
        methods=("pica", "state_only"),
        baselines=(),
        success="range",
        out="runs/dragmesh_per_object_range",
        checkpoints=("best", "last"),
        ema=0.5,
        units=True,
    ),
    "demo": DragmeshCfg(
        objects=("drawer_wide", "door_left"),
        methods=("pica", "state_only"),
        seeds=(0,),
        iterations=60,
        num_envs=32,
        num_steps_per_env=32,
        episodes=16,
        out="runs/demo",
    ),
}


def train_dir(cfg: DragmeshCfg, obj: str, method: str, seed: int) -> Path:
    """Where the policy that ``obj`` is evaluated with was trained."""
    return Path(cfg.out) / "train" / ("all" if cfg.over_all else obj) / f"{method}_s{seed}"


def _train_units(cfg: DragmeshCfg) -> list[str]:
    return ["all"] if cfg.over_all else list(cfg.objects)


def _train_job(cfg_dict: dict, obj: str, method: str, seed: int) -> str:
    import contextlib
    import io

    from contactmimic.rl.recipes import hand_recipe
    from contactmimic.runs.train import train

    cfg = DragmeshCfg(**cfg_dict)
    recipe = hand_recipe()
    tcfg = replace(
        recipe,
        method=method,
        iterations=cfg.iterations,
        num_steps_per_env=cfg.num_steps_per_env,
        seed=seed,
        save_interval=max(1, cfg.iterations // 6),
        fixed_std=None if cfg.learned_std else recipe.fixed_std,
        init_std=recipe.fixed_std if cfg.learned_std else recipe.init_std,
    )
    task = "open-all" if obj == "all" else f"open-{obj}"
    run_dir = Path(cfg.out) / "train" / obj / f"{method}_s{seed}"
    overrides = ({"objects": tuple(cfg.objects)} if obj == "all" else {}) | (
        {"success": cfg.success} if cfg.success != "demo" else {}
    )
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints a block per iteration
        train(task, tcfg, num_envs=cfg.num_envs, num_threads=1, run_dir=run_dir, task_overrides=overrides or None)
    return f"train {method} {obj} s{seed}"


def _trained(cfg: DragmeshCfg, obj: str, method: str, seed: int) -> bool:
    from contactmimic.rl.runner import finished

    return finished(Path(cfg.out) / "train" / obj / f"{method}_s{seed}", cfg.iterations)


def _policy_factories(cfg: DragmeshCfg) -> dict:
    from contactmimic.assets.articulated.library import resolve_object
    from contactmimic.baselines import AdaptiveOpener, ParallelJaw, TrajectoryTracking
    from contactmimic.eval.articulated import EmaPolicy
    from contactmimic.rl.runner import actor_from_checkpoint, best_checkpoint, latest_checkpoint
    from contactmimic.tasks.articulated.demo import grasp_and_demo

    def learned(method, choice="last", ema=None):
        def make(env, obj, seed):
            run = train_dir(cfg, obj, method, seed)
            actor = actor_from_checkpoint(best_checkpoint(run) if choice == "best" else latest_checkpoint(run), env)
            policy = lambda env, obs, stochastic: actor(obs, stochastic_output=stochastic)  # noqa: E731
            return policy if ema is None else EmaPolicy(policy, ema)

        return make

    def baseline(name):
        def make(env, obj, seed):
            key, spec, info = resolve_object(obj)
            grasp, demo = grasp_and_demo(key, lambda: (spec, info))
            if name == "parallel_jaw":
                return ParallelJaw(env, grasp, info.handle_site)
            if name == "adaptive":
                return AdaptiveOpener(env, grasp, info.handle_site, info.joint, info.demo_opening)
            return TrajectoryTracking(env, demo)

        return make

    factories = {}
    for m in cfg.methods:
        first = cfg.checkpoints[0]
        factories[m] = learned(m, first)
        if len(cfg.checkpoints) > 1:
            factories[f"{m}_last"] = learned(m, "last")
        if cfg.ema is not None:
            factories[f"{m}_ema"] = learned(m, first, cfg.ema)
    return factories | {b: baseline(b) for b in cfg.baselines}


def _eval_job(cfg_dict: dict, obj: str, damping: float) -> str:
    import torch

    from contactmimic.eval.articulated import MODES, evaluate, save_results

    torch.set_num_threads(1)
    cfg = DragmeshCfg(**cfg_dict)
    factories = _policy_factories(cfg)
    results = []
    for name, factory in factories.items():
        is_learned = name not in BASELINES
        seeds = {name: list(cfg.seeds) if is_learned else [0]}
        modes = MODES if is_learned else ("deterministic",)  # baselines ignore sampling
        part = evaluate(
            {name: factory}, seeds, [obj], episodes=cfg.episodes, damping_levels=(damping,), modes=modes, num_threads=1
        )
        results += part["results"]
    save_results({"results": results}, Path(cfg.out) / "eval" / f"{obj}_x{damping:g}.json")
    return f"eval {obj} x{damping:g}"


def unit_path(cfg: DragmeshCfg, obj: str, name: str, seed: int | None = None) -> Path:
    """A finished unit's results (``units``): a learned method's training seed, or a baseline (no seed)."""
    stem = name if seed is None else f"{name}_s{seed}"
    return Path(cfg.out) / "units" / obj / f"{stem}.json.gz"


def _write_gz(data: dict, path: Path) -> Path:
    import gzip

    from contactmimic.atomic import replacing

    with replacing(path) as tmp:
        Path(tmp).write_bytes(gzip.compress(json.dumps(data).encode()))
    return path


def _unit_job(cfg_dict: dict, obj: str, name: str, seed: int | None) -> str:
    """Train (resuming) and evaluate one unit; see ``DragmeshCfg.units``."""
    import torch

    from contactmimic.eval.articulated import MODES, evaluate

    torch.set_num_threads(1)
    cfg = DragmeshCfg(**cfg_dict)
    if seed is None:  # a baseline: scripted, one run, deterministic
        factories = _policy_factories(replace(cfg, methods=(), baselines=(name,)))
        seeds, modes = {name: [0]}, ("deterministic",)
    else:
        if not _trained(cfg, obj, name, seed):
            _train_job(cfg_dict, obj, name, seed)
        factories = _policy_factories(replace(cfg, methods=(name,), baselines=()))  # name, name_last, name_ema
        seeds, modes = {k: [seed] for k in factories}, MODES
    results = evaluate(
        factories, seeds, [obj], episodes=cfg.episodes, damping_levels=cfg.damping_levels, modes=modes, num_threads=1
    )["results"]
    unit = {"object": obj, "name": name, "seed": seed, "results": results}
    if seed is not None and cfg.curve:
        from contactmimic.eval.curve import learning_curve

        unit["curve"] = learning_curve(obj, {(name, seed): train_dir(cfg, obj, name, seed)}, damping=1.0)
    _write_gz(unit, unit_path(cfg, obj, name, seed))
    return f"unit {name} {obj}" + ("" if seed is None else f" s{seed}")


def _units(cfg: DragmeshCfg) -> list[tuple[str, str, int | None]]:
    """Every unit, seed-major (a sweep stopped part-way holds whole seeds), then the baselines."""
    return [(o, m, s) for s in cfg.seeds for o in cfg.objects for m in cfg.methods] + [
        (o, b, None) for o in cfg.objects for b in cfg.baselines
    ]


def restore_units(cfg: DragmeshCfg, folder: str | Path) -> int:
    """Copy a results folder's finished units (``folder/units/<object>/*.json.gz``) under ``cfg.out``
    where missing; returns how many were copied."""
    import shutil

    from contactmimic.atomic import replacing

    source = Path(folder) / "units"
    check(source.is_dir(), f"restore_from {folder}: no units/ there (a results folder of a `units` sweep keeps them).")
    copied = 0
    for obj, name, seed in _units(cfg):
        src = source / obj / unit_path(cfg, obj, name, seed).name
        dst = unit_path(cfg, obj, name, seed)
        if src.is_file() and not dst.is_file():
            with replacing(dst) as tmp:  # a half-copied file would read as a finished unit
                shutil.copyfile(src, tmp)
            copied += 1
    return copied


def merge_units(cfg: DragmeshCfg, *, whole_seeds: bool = False) -> tuple[list[dict], list[dict]]:
    """(result rows, curve rows) of every finished unit: the rows of one (method, object, damping, mode)
    from its seeds' units joined into one, its metrics recomputed over them, as the grouped
    evaluation writes it. ``whole_seeds``: only a (method, seed) whose units cover every object, so
    that a mean over objects never weights the objects of a seed part-way unequally."""
    import gzip

    from contactmimic.eval.articulated import Episode, summarize_episodes

    whole = {
        (name, seed)
        for _, name, seed in _units(cfg)
        if all(unit_path(cfg, o, name, seed).is_file() for o in cfg.objects)
    }
    rows: dict[tuple, dict] = {}
    curve = []
    for obj, name, seed in _units(cfg):
        path = unit_path(cfg, obj, name, seed)
        if not path.is_file() or (whole_seeds and (name, seed) not in whole):
            continue
        unit = json.loads(gzip.decompress(path.read_bytes()))
        curve += unit.get("curve", [])
        for r in unit["results"]:
            key = (r["method"], r["object"], r["damping"], r["mode"])
            rows.setdefault(key, {k: r[k] for k in ("method", "object", "damping", "mode")} | {"episodes_by_seed": {}})
            rows[key]["episodes_by_seed"].update(r["episodes_by_seed"])
    merged = []
    for row in rows.values():
        by_seed = dict(sorted(row["episodes_by_seed"].items(), key=lambda kv: int(kv[0])))
        groups = [[Episode(**e) for e in v] for v in by_seed.values()]
        merged.append(row | {"metrics": summarize_episodes(groups), "episodes_by_seed": by_seed})
    return merged, curve


def _curve_job(cfg_dict: dict, obj: str) -> str:
    import torch

    from contactmimic.atomic import write_json
    from contactmimic.eval.curve import learning_curve

    torch.set_num_threads(1)
    cfg = DragmeshCfg(**cfg_dict)
    runs = {(m, s): train_dir(cfg, obj, m, s) for m in cfg.methods for s in cfg.seeds}
    write_json({"rows": learning_curve(obj, runs, damping=1.0)}, Path(cfg.out) / "curve" / f"{obj}.json")
    return f"curve {obj}"


def run_dragmesh(cfg: DragmeshCfg, *, command: str | None = None) -> dict:
    """Run (or continue) the benchmark; returns paths of what it wrote."""
    start = time.perf_counter()
    jobs = JobsCfg(executor=cfg.executor, workers=cfg.workers or os.cpu_count() or 1, ray_address=cfg.ray_address)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(asdict(cfg), out / "config.json", indent=2)
    cfg_dict = asdict(cfg)
    if cfg.units:
        return _run_units(cfg, cfg_dict, jobs, out, start, command)
    # seed-major, so a run stopped part-way holds complete seeds (every object and method of seed 0 first)
    train_jobs = [
        (_train_job, cfg_dict, o, m, s)
        for s in cfg.seeds
        for o in _train_units(cfg)
        for m in cfg.methods
        if not _trained(cfg, o, m, s)
    ]
    run_jobs(train_jobs, jobs, "train")
    eval_jobs = [
        (_eval_job, cfg_dict, o, d)
        for o in cfg.objects
        for d in cfg.damping_levels
        if not (out / "eval" / f"{o}_x{d:g}.json").is_file()
    ]
    run_jobs(eval_jobs, jobs, "eval")
    if cfg.curve and cfg.methods:
        curve_jobs = [(_curve_job, cfg_dict, o) for o in cfg.objects if not (out / "curve" / f"{o}.json").is_file()]
        run_jobs(curve_jobs, jobs, "curve")
    results = []
    for o in cfg.objects:
        for d in cfg.damping_levels:
            results += json.loads((out / "eval" / f"{o}_x{d:g}.json").read_text())["results"]
    curve_rows = None
    if cfg.curve and cfg.methods:
        curve_rows = [r for o in cfg.objects for r in json.loads((out / "curve" / f"{o}.json").read_text())["rows"]]
    return _finish(cfg, out, results, curve_rows, start, command)


def _run_units(cfg: DragmeshCfg, cfg_dict: dict, jobs, out: Path, start: float, command: str | None) -> dict:
    if cfg.restore_from:
        log.info("restored %d units from %s", restore_units(cfg, cfg.restore_from), cfg.restore_from)
    run_jobs(
        [(_unit_job, cfg_dict, o, n, s) for o, n, s in _units(cfg) if not unit_path(cfg, o, n, s).is_file()],
        jobs,
        "unit",
    )
    results, curve_rows = merge_units(cfg)
    return _finish(cfg, out, results, curve_rows if cfg.curve and cfg.methods else None, start, command)


def _finish(
    cfg: DragmeshCfg, out: Path, results: list[dict], curve_rows: list[dict] | None, start: float, command: str | None
) -> dict:
    """The results JSON (header, rows, summary, training, curve), the report and the video."""
    from contactmimic.eval.articulated import MODES, results_header, save_results, summarize
    from contactmimic.eval.report import study_table, write_report

    seeds: dict[str, set[int]] = {}  # the seeds the rows hold (a units sweep part-way holds fewer)
    for r in results:
        seeds.setdefault(r["method"], set()).update(int(k) for k in r["episodes_by_seed"])
    seeds = {m: sorted(v) for m, v in seeds.items()}
    merged = results_header(
        episodes=cfg.episodes, damping_levels=cfg.damping_levels, modes=MODES, seeds=seeds, objects=list(cfg.objects)
    )
    merged |= {
        "results": results,
        "summary": summarize(results),
        "training": {
            "iterations": cfg.iterations,
            "num_envs": cfg.num_envs,
            "num_steps_per_env": cfg.num_steps_per_env,
        },
    }
    if cfg.units:  # which units the rows hold, per method: a partial sweep's means are over fewer objects
        coverage: dict[str, dict[str, int]] = {}
        for o, n, s in _units(cfg):
            entry = coverage.setdefault(n, {"done": 0, "of": 0})
            entry["of"] += 1
            entry["done"] += unit_path(cfg, o, n, s).is_file()
        merged["coverage"] = coverage
    if curve_rows is not None:
        from contactmimic.eval.curve import summarize_curve

        merged["curve"] = {
            "damping": 1.0,
            "mode": "deterministic",
            "rows": curve_rows,
            "summary": summarize_curve(curve_rows),
        }
    results_path = save_results(merged, out / "results.json")
    video = None
    if cfg.video and cfg.methods:
        video = _video(cfg, out)
    wall = time.perf_counter() - start
    report = write_report(results_path, out / "report.md", video=video, command=command, wall_s=wall)
    return {
        "results": str(results_path),
        "report": str(report),
        "video": video,
        "wall_s": wall,
        "table": study_table(merged),
    }


def _video(cfg: DragmeshCfg, out: Path) -> str | None:
    from contactmimic.eval.render import RenderUnavailableError, render_policy
    from contactmimic.rl.runner import latest_checkpoint

    method = cfg.methods[0]
    obj = cfg.objects[0]
    path = out / f"{method}_{obj}_x{max(cfg.damping_levels):g}.mp4"
    run = train_dir(cfg, obj, method, cfg.seeds[0])
    if not any(run.glob("model_*.pt")):  # a units sweep restored from a results folder trained nothing here
        log.warning("no video: %s holds no checkpoint", run)
        return None
    try:
        render_policy(
            latest_checkpoint(train_dir(cfg, obj, method, cfg.seeds[0])), obj, path, damping=max(cfg.damping_levels)
        )
    except RenderUnavailableError as err:
        log.warning("no video: %s", err)
        return None
    return str(path)


def preset(name: str, **overrides) -> DragmeshCfg:
    if name not in PRESETS:
        raise unknown_name("preset", name, PRESETS)
    return replace(PRESETS[name], **{k: v for k, v in overrides.items() if v is not None})
