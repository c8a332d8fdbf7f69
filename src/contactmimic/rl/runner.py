"""rsl_rl's ``OnPolicyRunner`` with run directories and atomic, validated checkpoints.

A run directory (``runs/<task>/<date>-<time>_<method>_s<seed>/``) holds ``config.json`` (the
resolved config: task, worlds, training config, the rsl_rl runner dict, versions), ``git.json``
(commit and whether the tree was dirty) plus rsl_rl's ``git/`` diffs, TensorBoard events, and
checkpoints ``model_<iteration>.pt``. Checkpoints are written to a temporary file and renamed, so
a run killed mid-write leaves the previous checkpoint intact; they carry a format tag and are
validated on load, so a corrupt or partial file is refused with a clear message.

Resuming continues the iteration count (the next iteration after the checkpoint's), the optimizer
state and the adaptive learning rate. This module knows no task id: ``runs/`` (above the registry)
trains, resumes and evaluates a task by its id.
"""

from __future__ import annotations

import datetime
import logging
import random
import subprocess
from pathlib import Path

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner

from contactmimic.atomic import replacing
from contactmimic.errors import ConfigError
from contactmimic.rl.configs import TrainCfg, runner_cfg
from contactmimic.rl.symmetry import share_the_actor_pass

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
        raise ConfigError(
            f"checkpoint {path} is corrupt or partial ({type(err).__name__}: {err}); "
            "use an earlier model_*.pt of the run."
        ) from err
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


def best_checkpoint(run_dir: str | Path, window: int = 5) -> Path:
    """The saved checkpoint with the highest training return (the DragMesh-2 reference's choice):
    TensorBoard's ``Train/mean_reward`` averaged over the ``window`` iterations up to each saved
    iteration. Falls back to the latest checkpoint when the run logged no returns."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = Path(run_dir)
    models = {int(p.stem.split("_")[1]): p for p in run.glob("model_*.pt")}
    if not models:
        raise ConfigError(f"{run} holds no model_*.pt checkpoint.")
    returns: dict[int, float] = {}
    for events in sorted(run.glob("events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        if "Train/mean_reward" in acc.Tags().get("scalars", []):
            returns |= {e.step: e.value for e in acc.Scalars("Train/mean_reward")}
    if not returns:
        return latest_checkpoint(run)

    def score(it: int) -> float:
        near = [returns[i] for i in range(it - window + 1, it + 1) if i in returns]
        return sum(near) / len(near) if near else -float("inf")

    return models[max(sorted(models), key=score)]


def finished(run_dir: str | Path, iterations: int) -> bool:
    """Whether ``run_dir`` holds a checkpoint of ``iterations`` iterations (how sweeps skip a training)."""
    run = Path(run_dir)
    if not run.is_dir() or not list(run.glob("model_*.pt")):
        return False
    return int(load_checkpoint(latest_checkpoint(run))["iter"]) >= iterations - 1


class ContactRunner(OnPolicyRunner):
    """rsl_rl's runner with atomic, validated checkpoints and resume that continues the count."""

    def __init__(
        self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu", run_info: dict | None = None
    ) -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        share_the_actor_pass(self.alg)  # the mirror loss from PPO's own actor pass (rl.symmetry)
        self.run_info = run_info or {}

    def save(self, path: str, infos: dict | None = None) -> None:
        data = self.alg.save()
        data |= {
            "iter": self.current_learning_iteration,
            "infos": infos,
            "format": CHECKPOINT_FORMAT,
            "run": self.run_info,
            "pica_iteration": getattr(self.alg, "iteration", None),
        }
        if hasattr(self.env, "state_dict"):  # e.g. the tracking task's start sampler, so a resume continues it
            data["env_state"] = self.env.state_dict()
        with replacing(path) as tmp:
            torch.save(data, tmp)

    def load(
        self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None
    ) -> dict:
        data = load_checkpoint(path)
        try:
            self.alg.load(data, load_cfg, strict)
        except RuntimeError as err:  # state dicts of another model
            raise ConfigError(f"checkpoint {path} does not fit this model: {err}") from err
        self.current_learning_iteration = int(data["iter"]) + 1
        if "env_state" in data and hasattr(self.env, "load_state_dict"):  # absent in older checkpoints
            self.env.load_state_dict(data["env_state"])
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
