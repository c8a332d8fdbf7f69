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
REPLAY_SETS = (
    "randomize",
    "augment",
    "observation_noise",
    "command_noise",
    "adaptive",
    "push_scale",
    "support_termination",
)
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


def policy_actor(path: str | Path, env, *, record_layers: bool = False) -> Callable:
    """``act(obs TensorDict) -> (N, A)`` deterministic actions of the policy file for ``env``;
    ``record_layers`` applies to an ONNX file (``OnnxActor``; a checkpoint's torch actor is probed
    through hooks instead, ``eval.probes.ActivationRecorder``)."""
    path = Path(path)
    if path.suffix == ".pt":
        from contactmimic.rl.runner import actor_from_checkpoint

        actor = actor_from_checkpoint(path, env)
        return lambda obs: actor(obs)
    return onnx_actor(path, read_onnx_metadata(path), record_layers=record_layers)


ACTIVATION_OPS = ("Elu", "Relu", "Tanh", "LeakyRelu", "Gelu", "Sigmoid", "Selu", "Softplus")
"""ONNX operators an exported activation layer becomes (torch's ``nn.ELU`` exports as ``Elu``, ...)."""


class OnnxActor:
    """The exported module through ONNX Runtime: ``state`` is the policy's state groups concatenated
    in their order, ``history`` its history group (when it has one).

    With ``record_layers``, each call also keeps what ``eval.probes.ActivationRecorder`` keeps of a
    torch actor: the first linear layer's input (``input``) and every activation's output
    (``hidden_0``, ...), in graph order. An exported policy does not expose them, so the graph's
    outputs are extended with those tensors before the session is made; the weights and the action
    output are unchanged. That lets the probes score the very files a results folder ships."""

    def __init__(self, path: Path, meta: dict, *, record_layers: bool = False) -> None:
        import onnx
        import onnxruntime as ort

        with reading(path, "ONNX policy"):
            model = onnx.load(str(path))
        self.layer_tensors: dict[str, str] = {}
        if record_layers:
            nodes = list(model.graph.node)
            first = next((n for n in nodes if n.op_type in ("Gemm", "MatMul")), None)
            activations = [n for n in nodes if n.op_type in ACTIVATION_OPS]
            if first is None or not activations:
                raise ConfigError(f"{path}: no linear layer or no activation in the graph; nothing to probe.")
            self.layer_tensors = {"input": first.input[0]} | {
                f"hidden_{i}": n.output[0] for i, n in enumerate(activations)
            }
            outputs = {o.name for o in model.graph.output}
            for tensor in self.layer_tensors.values():
                if tensor not in outputs:
                    model.graph.output.append(onnx.helper.make_tensor_value_info(tensor, onnx.TensorProto.FLOAT, None))
        self.session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
        self.output_names = [o.name for o in self.session.get_outputs()]
        history = meta.get("history_group")
        self.history = history
        self.state_groups = [g for g in meta["state_groups"] if g != history]
        self.fixed_batch = self.session.get_inputs()[0].shape[0] == 1  # exported before the batch axis was dynamic
        self.layers: dict[str, list[np.ndarray]] = {name: [] for name in self.layer_tensors}

    def _run(self, inputs: dict[str, np.ndarray]) -> list[np.ndarray]:
        if self.fixed_batch and len(inputs["state"]) > 1:  # one world at a time
            rows = [
                self.session.run(None, {k: v[i : i + 1] for k, v in inputs.items()})
                for i in range(len(inputs["state"]))
            ]
            return [np.concatenate([r[j] for r in rows]) for j in range(len(self.output_names))]
        return self.session.run(None, inputs)

    def __call__(self, obs) -> torch.Tensor:
        inputs = {"state": torch.cat([obs[g] for g in self.state_groups], dim=-1).float().numpy()}
        if self.history:
            inputs["history"] = obs[self.history].float().numpy()
        outputs = dict(zip(self.output_names, self._run(inputs), strict=True))
        for name, tensor in self.layer_tensors.items():
            value = np.asarray(outputs[tensor], dtype=np.float32)
            self.layers[name].append(value.reshape(len(value), -1))
        return torch.from_numpy(np.asarray(outputs[self.output_names[0]]))

    def close(self) -> None:
        """Nothing to unhook (the recorder's interface): the recorded layers stay readable."""


def onnx_actor(path: Path, meta: dict, *, record_layers: bool = False) -> OnnxActor:
    """``OnnxActor`` of an exported policy file (see there)."""
    return OnnxActor(Path(path), meta, record_layers=record_layers)
