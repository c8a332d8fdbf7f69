"""ONNX export of a trained policy, history encoder included, with the metadata a deployment needs.

Inputs: ``state`` (1, S) = the actor's state groups concatenated in order, and, for history
models, ``history`` (1, K, D); output ``actions`` (1, A), the Gaussian mean before the env's
clipping and scaling. Metadata (``metadata_props``, JSON values): the observation layout (groups,
terms and widths), the action mode, scale, clip and saturation, the actuated joint names in action order,
the control period, the method and the checkpoint's iteration, and for a deployment's own loop the
term scales, default joint positions, PD gains, effort limits and target ranges.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from contactmimic.atomic import replacing
from contactmimic.errors import ConfigError
from contactmimic.runs.train import policy_from_checkpoint


def env_metadata(env, groups: list[str]) -> dict:
    """What a deployment needs to know of ``env`` for a policy reading the state ``groups``: their
    layout and term scales, the action mode, scale, clip and saturation, the joints in action order, the control
    period, and for a deployment's own PD loop the default joint positions, gains, effort limits
    and target ranges."""
    first = getattr(env, "envs", [env])[0]
    layout = first.observation_manager.layout
    ids = [int(i) for i in first.actuator_ids]
    model = first.model
    return {
        "state_groups": groups,
        "state_layout": {g: layout[g] for g in groups},
        "state_scales": {g: [first.cfg.observations[g].terms[name].scale for name, _ in layout[g]] for g in groups},
        "action_mode": first.cfg.actions.mode,
        "action_scale": first.action_scale.tolist(),
        "action_clip": first.cfg.actions.clip,
        "action_saturate": first.cfg.actions.saturate,
        "joint_names": [model.actuator(i).name for i in ids],
        "control_dt": first.step_dt,
        "default_joint_pos": [float(v) for v in first.default_ctrl[first.actuator_ids]],
        "kp": [float(model.actuator_gainprm[i, 0]) for i in ids],
        "kd": [float(-model.actuator_biasprm[i, 2]) for i in ids],
        "effort_limit": [
            float(model.actuator_forcerange[i, 1]) if model.actuator_forcelimited[i] else float("inf") for i in ids
        ],
        "ctrl_range": [[float(v) for v in model.actuator_ctrlrange[i]] for i in ids],
    }


def _metadata(env, runner, data: dict) -> dict[str, str]:
    first = getattr(env, "envs", [env])[0]
    policy = runner.alg.get_policy()
    layout = first.observation_manager.layout
    history = getattr(policy, "_history_group", None)
    meta = env_metadata(env, list(policy.obs_groups)) | {
        "history_group": history,
        "history_layout": layout.get(history) if history else None,
        "history_shape": list(policy.history_shape) if history else None,
        "method": data["run"]["train_cfg"]["method"],
        "task": data["run"]["task"],
        "task_overrides": data["run"].get("task_overrides") or {},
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
    try:
        with replacing(out) as tmp:
            torch.onnx.export(
                module,
                module.get_dummy_inputs(),
                tmp,
                export_params=True,
                opset_version=18,
                input_names=module.input_names,
                output_names=module.output_names,
                dynamo=False,
                dynamic_axes={n: {0: "batch"} for n in (*module.input_names, *module.output_names)},
            )
            model = onnx.load(tmp)
            for key, value in _metadata(env, runner, data).items():
                entry = model.metadata_props.add()
                entry.key, entry.value = key, value
            onnx.save(model, tmp)
    finally:
        env.close()
    return out
