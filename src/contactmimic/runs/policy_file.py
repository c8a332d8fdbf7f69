"""A trained policy from its file, whichever form it has: a checkpoint (``.pt``) or an exported ONNX
file (``runs.export``, metadata included; what the package ships). Gives the task it was trained on,
the task overrides that shape its env (observations, actions), and an actor for that env, so the
evaluation, the viewer and the demo run either form the same way."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from contactmimic.errors import ConfigError, reading

SUFFIXES = (".pt", ".onnx")
REPLAY_SETS = ("randomize", "augment", "observation_noise", "command_noise", "adaptive", "push_scale",
               "support_termination")
"""Task overrides that an evaluation or a viewer sets itself (or that only shape training): a run's
own values of these are not carried into the env its policy is replayed in. ``support_termination``
is a training device: the protocol ends every policy's episodes by the same falls."""


def read_onnx_metadata(path: str | Path) -> dict:
    import onnx

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"no policy file {path} (or it is not a file).")
    with reading(path, "ONNX policy exported by `contactmimic export`"):
        return {p.key: json.loads(p.value) for p in onnx.load(str(path), load_external_data=False).metadata_props}


def policy_task(path: str | Path) -> tuple[str, dict, dict]:
    """(task id, the run's task overrides, ONNX metadata or {}) of a policy file."""
    path = Path(path)
    if path.suffix not in SUFFIXES:
        raise ConfigError(f"a policy file is a checkpoint (.pt) or an exported .onnx, got {path}.")
    if path.suffix == ".pt":
        from contactmimic.rl.runner import load_checkpoint

        run = load_checkpoint(path)["run"]
        return run["task"], dict(run.get("task_overrides") or {}), {}
    meta = read_onnx_metadata(path)
    if "task" not in meta:
        raise ConfigError(f"{path} lacks the 'task' metadata; export the policy with `contactmimic export`.")
    return meta["task"], dict(meta.get("task_overrides") or {}), meta


def replay_overrides(overrides: dict) -> dict:
    """The run's task overrides that shape its policy's env (observations, actions), without ``REPLAY_SETS``."""
    return {k: v for k, v in overrides.items() if k not in REPLAY_SETS}


def policy_actor(path: str | Path, env) -> Callable:
    """``act(obs TensorDict) -> (N, A)`` deterministic actions of the policy file for ``env``."""
    path = Path(path)
    if path.suffix == ".pt":
        from contactmimic.rl.runner import actor_from_checkpoint

        actor = actor_from_checkpoint(path, env)
        return lambda obs: actor(obs)
    return onnx_actor(path, read_onnx_metadata(path))


def onnx_actor(path: Path, meta: dict) -> Callable:
    """The exported module through ONNX Runtime: ``state`` is the policy's state groups concatenated
    in their order, ``history`` its history group (when it has one)."""
    import onnxruntime as ort

    with reading(path, "ONNX policy"):
        session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    history = meta.get("history_group")
    state_groups = [g for g in meta["state_groups"] if g != history]
    fixed_batch = session.get_inputs()[0].shape[0] == 1  # exported before the batch axis was dynamic

    def act(obs) -> torch.Tensor:
        inputs = {"state": torch.cat([obs[g] for g in state_groups], dim=-1).float().numpy()}
        if history:
            inputs["history"] = obs[history].float().numpy()
        if fixed_batch and len(inputs["state"]) > 1:  # one world at a time
            rows = [session.run(None, {k: v[i:i + 1] for k, v in inputs.items()})[0]
                    for i in range(len(inputs["state"]))]
            return torch.from_numpy(np.concatenate(rows))
        return torch.from_numpy(np.asarray(session.run(None, inputs)[0]))

    return act
