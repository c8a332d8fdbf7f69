"""ONNX export of a trained policy, history encoder included, with the metadata a deployment needs.

Inputs: ``state`` (1, S) = the actor's state groups concatenated in order, and, for history
models, ``history`` (1, K, D); output ``actions`` (1, A), the Gaussian mean before the env's
clipping and scaling. Metadata (``metadata_props``, JSON values): the observation layout (groups,
terms and widths), the action mode, scale and clip, the actuated joint names in action order,
the control period, the method and the checkpoint's iteration.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import torch

from contactmimic.errors import ConfigError
from contactmimic.rl.runner import policy_from_checkpoint


def _metadata(env, runner, data: dict) -> dict[str, str]:
    envs = getattr(env, "envs", [env])
    first = envs[0]
    policy = runner.alg.get_policy()
    layout = first.observation_manager.layout
    groups = list(policy.obs_groups)
    history = getattr(policy, "_history_group", None)
    meta = {
        "state_groups": groups,
        "state_layout": {g: layout[g] for g in groups},
        "history_group": history,
        "history_layout": layout.get(history) if history else None,
        "history_shape": list(policy.history_shape) if history else None,
        "action_mode": first.cfg.actions.mode,
        "action_scale": first.cfg.actions.scale,
        "action_clip": first.cfg.actions.clip,
        "joint_names": [first.model.actuator(int(i)).name for i in first.actuator_ids],
        "control_dt": first.step_dt,
        "method": data["run"]["train_cfg"]["method"],
        "task": data["run"]["task"],
        "iteration": int(data["iter"]),
    }
    return {k: json.dumps(v) for k, v in meta.items()}


def export_onnx(checkpoint: str | Path, out: str | Path | None = None) -> Path:
    """Write ``policy.onnx`` next to the checkpoint (or to ``out``) and return its path."""
    import onnx

    checkpoint = Path(checkpoint)
    out = Path(out) if out is not None else checkpoint.with_suffix(".onnx")
    if out.suffix != ".onnx":
        raise ConfigError(f"export: the output must be an .onnx file, got {out}.")
    env, runner, data = policy_from_checkpoint(checkpoint, num_envs=1)
    policy = runner.alg.get_policy()
    module = policy.as_onnx()
    module.eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".onnx.tmp")
    os.close(fd)
    try:
        torch.onnx.export(module, module.get_dummy_inputs(), tmp, export_params=True, opset_version=18,
                          input_names=module.input_names, output_names=module.output_names, dynamo=False)
        model = onnx.load(tmp)
        for key, value in _metadata(env, runner, data).items():
            entry = model.metadata_props.add()
            entry.key, entry.value = key, value
        onnx.save(model, tmp)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        env.close()
    return out
