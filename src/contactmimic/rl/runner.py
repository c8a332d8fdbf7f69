"""Runs: train, resume and evaluate on rsl_rl's ``OnPolicyRunner``, with run directories.

A run directory (``runs/<task>/<date>-<time>_<method>_s<seed>/``) holds ``config.json`` (the
resolved config: task, worlds, training config, the rsl_rl runner dict, versions), ``git.json``
(commit and whether the tree was dirty) plus rsl_rl's ``git/`` diffs, TensorBoard events, and
checkpoints ``model_<iteration>.pt``. Checkpoints are written to a temporary file and renamed, so
a run killed mid-write leaves the previous checkpoint intact; they carry a format tag and are
validated on load, so a corrupt or partial file is refused with a clear message.

Resuming continues the iteration count (the next iteration after the checkpoint's), the optimizer
state and the adaptive learning rate. Seeding: Python, NumPy and torch from the run's seed, the env
from the same seed, so two CPU runs with one seed produce the same first iterations.
"""

from __future__ import annotations

import datetime
import logging
import random
import subprocess
import time
from dataclasses import asdict, replace
from pathlib import Path

import mujoco
import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner

from contactmimic.atomic import replacing, write_json
from contactmimic.envs.mixed import make_env, with_sim
from contactmimic.errors import ConfigError
from contactmimic.registry import make_env_cfg
from contactmimic.rl.configs import TrainCfg, runner_cfg
from contactmimic.rl.distributed import current_rank

log = logging.getLogger(__name__)
CHECKPOINT_FORMAT = "contactmimic-checkpoint/1"
REQUIRED_KEYS = ("actor_state_dict", "critic_state_dict", "optimizer_state_dict", "iter", "format", "run")


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def git_state(path: Path) -> dict:
    def run(*args: str) -> str | None:
        try:
            return subprocess.run(["git", *args], cwd=path, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    commit = run("rev-parse", "HEAD")
    status = run("status", "--porcelain")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def load_checkpoint(path: str | Path) -> dict:
    """A validated checkpoint dict; raises ConfigError naming what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"checkpoint {path} does not exist.")
    try:
        data = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as err:  # torch raises EOFError, RuntimeError, UnpicklingError... on damaged files
        raise ConfigError(f"checkpoint {path} is corrupt or partial ({type(err).__name__}: {err}); "
                          "use an earlier model_*.pt of the run.") from err
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"checkpoint {path} is not a {CHECKPOINT_FORMAT} checkpoint.")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ConfigError(f"checkpoint {path} is incomplete: missing {missing}.")
    return data


def latest_checkpoint(run_dir: Path) -> Path:
    models = sorted(run_dir.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    if not models:
        raise ConfigError(f"{run_dir} holds no model_*.pt checkpoint to resume from.")
    return models[-1]


def finished(run_dir: str | Path, iterations: int) -> bool:
    """Whether ``run_dir`` holds a checkpoint of ``iterations`` iterations (how sweeps skip a training)."""
    run = Path(run_dir)
    if not run.is_dir() or not list(run.glob("model_*.pt")):
        return False
    return int(load_checkpoint(latest_checkpoint(run))["iter"]) >= iterations - 1


class ContactRunner(OnPolicyRunner):
    """rsl_rl's runner with atomic, validated checkpoints and resume that continues the count."""

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu",
                 run_info: dict | None = None) -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.run_info = run_info or {}

    def save(self, path: str, infos: dict | None = None) -> None:
        data = self.alg.save()
        data |= {"iter": self.current_learning_iteration, "infos": infos, "format": CHECKPOINT_FORMAT,
                 "run": self.run_info, "pica_iteration": getattr(self.alg, "iteration", None)}
        with replacing(path) as tmp:
            torch.save(data, tmp)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict:
        data = load_checkpoint(path)
        try:
            self.alg.load(data, load_cfg, strict)
        except RuntimeError as err:  # state dicts of another model
            raise ConfigError(f"checkpoint {path} does not fit this model: {err}") from err
        self.current_learning_iteration = int(data["iter"]) + 1
        if hasattr(self.alg, "iteration"):
            self.alg.iteration = int(data.get("pica_iteration") or self.current_learning_iteration)
        return data.get("infos") or {}


def obs_groups_of(env) -> dict[str, list[str]]:
    """The observation sets of the env's groups: actor and critic, each with the history if any."""
    history = ["history"] if "history" in env.get_observations().keys() else []  # noqa: SIM118 (TensorDict)
    return {"actor": ["actor", *history], "critic": ["critic", *history]}


def new_run_dir(root: str | Path, task: str, method: str, seed: int) -> Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    run_dir = Path(root) / task / f"{stamp}_{method}_s{seed}"
    run_dir.mkdir(parents=True, exist_ok=False)
    return run_dir


def build(task: str, cfg: TrainCfg, *, num_envs: int, num_threads: int | None = None,
          log_dir: Path | None = None, run_info: dict | None = None,
          task_overrides: dict | None = None, sim: dict | None = None) -> tuple[object, ContactRunner]:
    """The env and the runner of a training config (nothing trained yet). ``task_overrides`` go to
    the task's config factory (e.g. ``objects`` of ``open-all``); ``sim`` replaces fields of its
    ``SimCfg`` (``backend``, ``device``); the runner runs on the env's device."""
    seed_everything(cfg.seed)
    threads = {} if num_threads is None else {"num_threads": num_threads}
    try:
        env_cfg = make_env_cfg(task, num_envs=num_envs, seed=cfg.seed, **threads, **(task_overrides or {}))
    except TypeError as err:
        import inspect

        from contactmimic.registry import get_task

        factory = get_task(task).env_cfg
        names = sorted(inspect.signature(factory).parameters)
        raise ConfigError(f"task {task!r} does not take the overrides {sorted(task_overrides or {})}: {err}; "
                          f"its config takes {names}.") from err
    if sim:
        env_cfg = with_sim(env_cfg, **sim)
    env = make_env(env_cfg)
    runner = ContactRunner(env, runner_cfg(cfg, obs_groups=obs_groups_of(env)),
                           log_dir=None if log_dir is None else str(log_dir),
                           run_info=run_info, device=str(env.device))
    return env, runner


def train(task: str, cfg: TrainCfg, *, num_envs: int = 64, num_threads: int | None = None,
          runs_root: str | Path = "runs", resume: str | Path | None = None, run_dir: str | Path | None = None,
          task_overrides: dict | None = None, backend: str = "cpu", device: str = "cpu") -> Path | None:
    """Train (or resume) and return the run directory. ``run_dir``: use this directory, resuming
    from its latest checkpoint if it has one (how benchmark sweeps continue after an interruption).

    Under torchrun (``rl.distributed``) every rank trains on its own GPU with the warp backend and
    its seed offset by its rank; rank 0 alone writes (and returns) the run directory, the others
    return None."""
    rank = current_rank()
    if rank.distributed:
        backend, device = "warp", rank.device
        cfg = replace(cfg, seed=rank.seed(cfg.seed))
    if run_dir is not None and Path(run_dir).is_dir() and list(Path(run_dir).glob("model_*.pt")):
        resume = run_dir
    if resume is not None:
        resume = Path(resume)
        checkpoint = resume if resume.is_file() else latest_checkpoint(resume)
        saved = load_checkpoint(checkpoint)
        run_dir = checkpoint.parent
        run = saved["run"]
        task, num_envs = run["task"], run["num_envs"]
        task_overrides = run.get("task_overrides")
        cfg = TrainCfg(**{**run["train_cfg"], "iterations": cfg.iterations})
    elif run_dir is not None:
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        checkpoint = None
    else:  # ranks other than 0 write nothing (rsl_rl logs and saves on rank 0 only)
        run_dir = new_run_dir(runs_root, task, cfg.method, cfg.seed) if rank.writes else None
        checkpoint = None
    run_info = {"task": task, "num_envs": num_envs, "train_cfg": asdict(cfg), "task_overrides": task_overrides or {}}
    env, runner = build(task, cfg, num_envs=num_envs, num_threads=num_threads, log_dir=run_dir, run_info=run_info,
                        task_overrides=task_overrides, sim={"backend": backend, "device": device})
    runner.add_git_repo_to_log(__file__)
    if checkpoint is None and rank.writes:
        config = {**run_info, "runner": runner.cfg, "mujoco_version": mujoco.__version__,
                  "torch_version": torch.__version__, "backend": backend, "device": device,
                  "world_size": rank.world_size}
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


def actor_from_checkpoint(checkpoint: str | Path, env) -> torch.nn.Module:
    """The trained actor of ``checkpoint``, built for ``env``'s observations, in eval mode."""
    from rsl_rl.utils import resolve_class

    data = load_checkpoint(checkpoint)
    rcfg = runner_cfg(TrainCfg(**data["run"]["train_cfg"]), obs_groups=obs_groups_of(env))
    actor_class, actor_cfg = resolve_class(rcfg["actor"])
    actor = actor_class(env.get_observations(), rcfg["obs_groups"], "actor", env.num_actions, **actor_cfg)
    try:
        actor.load_state_dict(data["actor_state_dict"])
    except RuntimeError as err:
        raise ConfigError(f"checkpoint {checkpoint} does not fit this env's observations: {err}") from err
    return actor.eval()


def policy_from_checkpoint(checkpoint: str | Path, *, num_envs: int, num_threads: int | None = None,
                           task: str | None = None):
    """(env, runner, checkpoint dict) with the checkpoint's weights loaded."""
    data = load_checkpoint(checkpoint)
    run = data["run"]
    cfg = TrainCfg(**run["train_cfg"])
    overrides = run.get("task_overrides") if task is None else None
    env, runner = build(task or run["task"], cfg, num_envs=num_envs, num_threads=num_threads, run_info=run,
                        task_overrides=overrides)
    runner.load(str(checkpoint))
    return env, runner, data


def _termination_values(env) -> dict[str, torch.Tensor]:
    envs = getattr(env, "envs", [env])
    names = [name for name, _, _ in envs[0].termination_manager._terms]
    return {n: torch.cat([e.termination_manager.value(n) for e in envs]) for n in names}


def evaluate(checkpoint: str | Path, *, episodes: int = 20, num_envs: int = 16, stochastic: bool = False,
             task: str | None = None, seed: int = 1000) -> dict:
    """Episode statistics of the checkpoint's policy (mean action, or sampled with ``stochastic``)."""
    env, runner, data = policy_from_checkpoint(checkpoint, num_envs=num_envs, task=task)
    torch.manual_seed(seed)
    policy = runner.alg.get_policy()
    runner.alg.eval_mode()
    obs = env.get_observations()
    returns = torch.zeros(env.num_envs)
    lengths = torch.zeros(env.num_envs)
    finished: list[dict] = []
    start = time.perf_counter()
    with torch.inference_mode():
        while len(finished) < episodes:
            actions = policy(obs, stochastic_output=stochastic)
            obs, rewards, dones, _ = env.step(actions)
            returns += rewards
            lengths += 1
            ends = _termination_values(env)
            for i in torch.nonzero(dones).flatten().tolist():
                finished.append({"return": float(returns[i]), "length": int(lengths[i]),
                                 **{f"ended_by_{n}": bool(v[i]) for n, v in ends.items()}})
            returns[dones] = 0.0
            lengths[dones] = 0.0
    env.close()
    finished = finished[:episodes]
    keys = [k for k in finished[0] if k.startswith("ended_by_")]
    return {
        "task": task or data["run"]["task"], "checkpoint": str(checkpoint), "iteration": int(data["iter"]),
        "method": data["run"]["train_cfg"]["method"], "episodes": len(finished), "stochastic": stochastic,
        "mean_return": float(np.mean([e["return"] for e in finished])),
        "mean_length": float(np.mean([e["length"] for e in finished])),
        **{k.replace("ended_by_", "rate_"): float(np.mean([e[k] for e in finished])) for k in keys},
        "seed": seed, "mujoco_version": mujoco.__version__, "backend": "cpu",
        "wall_s": time.perf_counter() - start,
    }
