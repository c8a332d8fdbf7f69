"""Train, resume and rebuild the policy of a task id: the one route from a task id, a training
config and the sim settings to an env and rsl_rl's runner.

Seeding: Python, NumPy and torch from the run's seed, the env from the same seed, so two CPU runs
with one seed produce the same first iterations. The sim settings (worlds, threads, backend,
device) are applied once, by ``registry.make_env_cfg``; a resume keeps the run's worlds and a
torchrun keeps the warp backend, and a request to change either is refused.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, replace
from pathlib import Path

import mujoco
import torch

from contactmimic.atomic import write_json
from contactmimic.envs.mixed import make_env
from contactmimic.errors import ConfigError
from contactmimic.registry import get_task, make_env_cfg
from contactmimic.rl.configs import TrainCfg, runner_cfg
from contactmimic.rl.distributed import current_rank
from contactmimic.rl.runner import (
    ContactRunner,
    git_state,
    latest_checkpoint,
    load_checkpoint,
    new_run_dir,
    obs_groups_of,
    seed_everything,
)

log = logging.getLogger(__name__)


def build(
    task: str,
    cfg: TrainCfg,
    *,
    num_envs: int | None = None,
    num_threads: int | None = None,
    backend: str | None = None,
    device: str | None = None,
    log_dir: Path | None = None,
    run_info: dict | None = None,
    task_overrides: dict | None = None,
) -> tuple[object, ContactRunner]:
    """The env and the runner of a training config (nothing trained yet). ``task_overrides`` go to
    the task's config factory (e.g. ``objects`` of ``open-all``); the sim settings (None: the task's
    default) are applied by ``registry.make_env_cfg``; the runner runs on the env's device."""
    seed_everything(cfg.seed)
    env_cfg = make_env_cfg(
        task,
        num_envs=num_envs,
        num_threads=num_threads,
        backend=backend,
        device=device,
        seed=cfg.seed,
        **(task_overrides or {}),
    )
    env = make_env(env_cfg)
    if cfg.symmetry:
        env.mirror  # noqa: B018 (fails here, in one line, for a task without a mirror, not at the first update)
    runner = ContactRunner(
        env,
        runner_cfg(cfg, obs_groups=obs_groups_of(env)),
        log_dir=None if log_dir is None else str(log_dir),
        run_info=run_info,
        device=str(env.device),
    )
    return env, runner


def train(
    task: str,
    cfg: TrainCfg | None = None,
    *,
    num_envs: int | None = None,
    num_threads: int | None = None,
    runs_root: str | Path = "runs",
    resume: str | Path | None = None,
    run_dir: str | Path | None = None,
    task_overrides: dict | None = None,
    backend: str | None = None,
    device: str | None = None,
) -> Path | None:
    """Train (or resume) and return the run directory. ``cfg``: the training config (None: the task's
    registered recipe). ``run_dir``: use this directory, resuming from its latest checkpoint if it
    has one (how benchmark sweeps continue after an interruption); a resume keeps the run's config
    and takes only ``cfg.iterations``.

    Under torchrun (``rl.distributed``) every rank trains on its own GPU with the warp backend and
    its seed offset by its rank; rank 0 alone writes (and returns) the run directory, the others
    return None. A setting that cannot hold is refused, never silently replaced: another backend
    under torchrun, or on resume a ``num_envs`` other than the run's."""
    rank = current_rank()
    if cfg is None and resume is None and not (run_dir is not None and list(Path(run_dir).glob("model_*.pt"))):
        cfg = get_task(task).recipe()
    if rank.distributed:
        if backend not in (None, "warp"):
            raise ConfigError(
                f"train under torchrun: every rank runs the warp backend on its GPU; backend "
                f"{backend!r} cannot be distributed (leave --backend out)."
            )
        backend, device = "warp", rank.device
        cfg = replace(cfg, seed=rank.seed(cfg.seed))
    if run_dir is not None and Path(run_dir).is_dir() and list(Path(run_dir).glob("model_*.pt")):
        resume = run_dir
    if resume is not None:
        resume = Path(resume)
        checkpoint = resume if resume.is_file() else latest_checkpoint(resume)
        saved = load_checkpoint(checkpoint)
        run_dir = checkpoint.parent
        for stale in run_dir.glob("tmp*.pt.tmp"):  # a write the kill interrupted; the checkpoint before it is whole
            stale.unlink()
        run = saved["run"]
        if num_envs is not None and num_envs != run["num_envs"]:
            raise ConfigError(
                f"resume {run_dir}: the run trains {run['num_envs']} worlds; num_envs {num_envs} would "
                "change it (leave --num-envs out, or start a new run)."
            )
        task, num_envs = run["task"], run["num_envs"]
        saved_overrides = run.get("task_overrides") or {}
        if task_overrides is not None and _as_json(task_overrides) != _as_json(saved_overrides):
            raise ConfigError(
                f"resume {run_dir}: the run trains with the task overrides {saved_overrides}; "
                f"{task_overrides} would change it (leave --set out, or start a new run)."
            )
        task_overrides = saved_overrides
        cfg = TrainCfg(**{**run["train_cfg"], **({"iterations": cfg.iterations} if cfg is not None else {})})
    elif run_dir is not None:
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        checkpoint = None
    else:  # ranks other than 0 write nothing (rsl_rl logs and saves on rank 0 only)
        run_dir = new_run_dir(runs_root, task, cfg.method, cfg.seed) if rank.writes else None
        checkpoint = None
    env, runner = build(
        task,
        cfg,
        num_envs=num_envs,
        num_threads=num_threads,
        log_dir=run_dir,
        backend=backend,
        device=device,
        task_overrides=task_overrides,
    )
    run_info = {
        "task": task,
        "num_envs": env.num_envs,
        "train_cfg": asdict(cfg),
        "task_overrides": task_overrides or {},
    }
    runner.run_info = run_info
    runner.add_git_repo_to_log(__file__)
    if checkpoint is None and rank.writes:
        config = {
            **run_info,
            "runner": runner.cfg,
            "mujoco_version": mujoco.__version__,
            "torch_version": torch.__version__,
            "backend": backend or "cpu",
            "device": str(env.device),
            "world_size": rank.world_size,
        }
        write_json(config, run_dir / "config.json", indent=2, default=str)
        write_json(git_state(Path(__file__).parent), run_dir / "git.json", indent=2, default=str)
    else:
        runner.load(str(checkpoint))
        log.info("resuming %s from iteration %d", run_dir, runner.current_learning_iteration)
    remaining = cfg.iterations - runner.current_learning_iteration
    if remaining > 0:
        runner.learn(remaining)
    env.close()
    return run_dir


def policy_from_checkpoint(
    checkpoint: str | Path, *, num_envs: int, num_threads: int | None = None, task: str | None = None
):
    """(env, runner, checkpoint dict) with the checkpoint's weights loaded."""
    data = load_checkpoint(checkpoint)
    run = data["run"]
    cfg = TrainCfg(**run["train_cfg"])
    overrides = run.get("task_overrides") if task is None else None
    env, runner = build(
        task or run["task"], cfg, num_envs=num_envs, num_threads=num_threads, run_info=run, task_overrides=overrides
    )
    runner.load(str(checkpoint))
    return env, runner, data


def _as_json(value) -> str:
    """A config's JSON text (tuples as lists, keys sorted): equal configs compare equal after a save."""
    return json.dumps(value, sort_keys=True, default=str)
