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
        check(self.iterations >= 1 and self.episodes >= 1 and self.num_envs >= 1 and len(self.seeds) >= 1,
              "iterations, episodes, num_envs and seeds must be positive.")


PRESETS = {
    "full": DragmeshCfg(),
    "per_object": DragmeshCfg(methods=("pica", "state_only"), out="runs/dragmesh_per_object",
                              checkpoints=("best", "last"), ema=0.5),
    # the third pass: the study's five other learned rows per object, and PICA and state-only
    # trained for the joint-range success; each beside ``per_object``'s committed results
    "per_object_methods": DragmeshCfg(methods=("flat_history", "gru", "transformer", "gla_no_pica", "pica_no_gla"),
                                      baselines=(), out="runs/dragmesh_per_object_methods",
                                      checkpoints=("best", "last"), ema=0.5),
    "per_object_range": DragmeshCfg(methods=("pica", "state_only"), baselines=(), success="range",
                                    out="runs/dragmesh_per_object_range", checkpoints=("best", "last"), ema=0.5),
    "demo": DragmeshCfg(objects=("drawer_wide", "door_left"), methods=("pica", "state_only"), seeds=(0,),
                        iterations=60, num_envs=32, num_steps_per_env=32, episodes=16, out="runs/demo"),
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
    tcfg = replace(recipe, method=method, iterations=cfg.iterations, num_steps_per_env=cfg.num_steps_per_env,
                   seed=seed, save_interval=max(1, cfg.iterations // 6),
                   fixed_std=None if cfg.learned_std else recipe.fixed_std,
                   init_std=recipe.fixed_std if cfg.learned_std else recipe.init_std)
    task = "open-all" if obj == "all" else f"open-{obj}"
    run_dir = Path(cfg.out) / "train" / obj / f"{method}_s{seed}"
    overrides = ({"objects": tuple(cfg.objects)} if obj == "all" else {}) | (
        {"success": cfg.success} if cfg.success != "demo" else {})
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
        part = evaluate({name: factory}, seeds, [obj], episodes=cfg.episodes, damping_levels=(damping,),
                        modes=modes, num_threads=1)
        results += part["results"]
    save_results({"results": results}, Path(cfg.out) / "eval" / f"{obj}_x{damping:g}.json")
    return f"eval {obj} x{damping:g}"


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
    from contactmimic.eval.articulated import MODES, results_header, save_results, summarize
    from contactmimic.eval.report import study_table, write_report

    start = time.perf_counter()
    jobs = JobsCfg(executor=cfg.executor, workers=cfg.workers or os.cpu_count() or 1, ray_address=cfg.ray_address)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(asdict(cfg), out / "config.json", indent=2)
    cfg_dict = asdict(cfg)
    # seed-major, so a run stopped part-way holds complete seeds (every object and method of seed 0 first)
    train_jobs = [(_train_job, cfg_dict, o, m, s) for s in cfg.seeds for o in _train_units(cfg) for m in cfg.methods
                  if not _trained(cfg, o, m, s)]
    run_jobs(train_jobs, jobs, "train")
    eval_jobs = [(_eval_job, cfg_dict, o, d) for o in cfg.objects for d in cfg.damping_levels
                 if not (out / "eval" / f"{o}_x{d:g}.json").is_file()]
    run_jobs(eval_jobs, jobs, "eval")
    if cfg.curve and cfg.methods:
        curve_jobs = [(_curve_job, cfg_dict, o) for o in cfg.objects if not (out / "curve" / f"{o}.json").is_file()]
        run_jobs(curve_jobs, jobs, "curve")
    results = []
    for o in cfg.objects:
        for d in cfg.damping_levels:
            results += json.loads((out / "eval" / f"{o}_x{d:g}.json").read_text())["results"]
    learned_names = [m for m in _policy_factories(cfg) if m not in BASELINES]
    seeds = {m: list(cfg.seeds) for m in learned_names} | {b: [0] for b in cfg.baselines}
    merged = results_header(episodes=cfg.episodes, damping_levels=cfg.damping_levels, modes=MODES, seeds=seeds,
                            objects=list(cfg.objects))
    merged |= {"results": results, "summary": summarize(results), "training": {
        "iterations": cfg.iterations, "num_envs": cfg.num_envs, "num_steps_per_env": cfg.num_steps_per_env}}
    if cfg.curve and cfg.methods:
        from contactmimic.eval.curve import summarize_curve

        rows = [r for o in cfg.objects for r in json.loads((out / "curve" / f"{o}.json").read_text())["rows"]]
        merged["curve"] = {"damping": 1.0, "mode": "deterministic", "rows": rows, "summary": summarize_curve(rows)}
    results_path = save_results(merged, out / "results.json")
    video = None
    if cfg.video and cfg.methods:
        video = _video(cfg, out)
    wall = time.perf_counter() - start
    report = write_report(results_path, out / "report.md", video=video, command=command, wall_s=wall)
    return {"results": str(results_path), "report": str(report), "video": video, "wall_s": wall,
            "table": study_table(merged)}


def _video(cfg: DragmeshCfg, out: Path) -> str | None:
    from contactmimic.eval.render import RenderUnavailableError, render_policy
    from contactmimic.rl.runner import latest_checkpoint

    method = cfg.methods[0]
    obj = cfg.objects[0]
    path = out / f"{method}_{obj}_x{max(cfg.damping_levels):g}.mp4"
    try:
        render_policy(latest_checkpoint(train_dir(cfg, obj, method, cfg.seeds[0])), obj, path,
                      damping=max(cfg.damping_levels))
    except RenderUnavailableError as err:
        log.warning("no video: %s", err)
        return None
    return str(path)


def preset(name: str, **overrides) -> DragmeshCfg:
    if name not in PRESETS:
        raise unknown_name("preset", name, PRESETS)
    return replace(PRESETS[name], **{k: v for k, v in overrides.items() if v is not None})
