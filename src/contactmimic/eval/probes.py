"""Linear probes: does a policy's input or hidden layer linearly encode the true contact of each body?

Record, during evaluation rollouts, the policy input and every hidden layer's activations
(``ActivationRecorder``: forward hooks on the activation modules), with the simulator's true contact
per body and the commanded (reference) label. ``probe_layers`` fits one logistic regression per
(layer, body) on a split by episode (no episode in both sets) and reports on the held-out episodes:

- ``f1``: class-balanced (macro over contact / no contact) F1 of the probe;
- ``chance``: the macro F1 of guessing at the training set's contact rate (mean of 20 draws);
- ``reference``: the macro F1 of the reference label itself as the predictor of true contact;
- ``shuffled``: the probe refitted on training labels shuffled across samples, mean of 5 shuffles
  (a control that must come out near chance, else the probe fits something other than the layer).

Why scikit-learn: its logistic regression and F1 are the standard ones; nothing here needs more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from torch import nn

from contactmimic.errors import check

SHUFFLES = 5
"""Shuffled-label refits averaged: one fit on noise lands on a random direction, which in a few
dimensions can correlate with a real signal by chance (|cos| ~ 1/sqrt(D))."""
ACTIVATIONS = (nn.ELU, nn.ReLU, nn.Tanh, nn.LeakyReLU, nn.GELU, nn.SiLU, nn.Sigmoid)


class ActivationRecorder:
    """Collects the input of the first linear layer of ``module`` to run (the policy's input, as its
    network sees it: groups concatenated, normalized if the policy normalizes) and the output of every
    activation layer, in the order they run (``input``, ``hidden_0``, ``hidden_1``, ...), over all
    forward calls.

    The order is taken from the first forward call, not from ``module.modules()``: rsl_rl's models
    register their head (``mlp``) before the encoder that feeds it (``state_encoder``), so the
    registration order would call the encoder's output the input and number the layers out of order
    (what this recorder did before 2026-12-21). An ONNX policy's layers (``runs.policy_file.OnnxActor``)
    come in graph order, the same execution order, and a test holds the two equal."""

    def __init__(self, module: nn.Module) -> None:
        self.layers: dict[str, list[np.ndarray]] = {"input": []}
        linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
        check(bool(linears), "ActivationRecorder: the module has no linear layer.")
        activations = [m for m in module.modules() if isinstance(m, ACTIVATIONS)]
        check(bool(activations), "ActivationRecorder: the module has no activation layers to record.")
        self._first: nn.Module | None = None
        self._names: dict[int, str] = {}
        self._hooks = [m.register_forward_pre_hook(self._record_input) for m in linears]
        self._hooks += [m.register_forward_hook(self._record) for m in activations]

    def _record_input(self, module, args) -> None:
        if self._first is None:
            self._first = module
        if module is self._first:
            self.layers["input"].append(args[0].detach().float().cpu().numpy().reshape(len(args[0]), -1))

    def _record(self, module, _args, output) -> None:
        name = self._names.get(id(module))
        if name is None:  # first call: names follow execution
            name = self._names[id(module)] = f"hidden_{len(self._names)}"
            self.layers[name] = []
        self.layers[name].append(output.detach().float().cpu().numpy().reshape(len(output), -1))

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: np.concatenate(chunks) for name, chunks in self.layers.items() if chunks}

    def close(self) -> None:
        for hook in self._hooks:
            hook.remove()
        self._hooks = []


@dataclass(frozen=True)
class ProbeResult:
    f1: float
    chance: float
    reference: float | None
    shuffled: float
    positives_test: int

    def as_dict(self) -> dict:
        return {
            "f1": self.f1,
            "chance": self.chance,
            "reference": self.reference,
            "shuffled": self.shuffled,
            "positives_test": self.positives_test,
        }


def split_by_episode(episodes: np.ndarray, test_fraction: float = 0.3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (train, test) masks over samples; every episode falls wholly in one of them."""
    ids = np.unique(episodes)
    check(len(ids) >= 2, f"split_by_episode: need at least 2 episodes, got {len(ids)}.")
    rng = np.random.default_rng(seed)
    test_ids = rng.choice(ids, size=max(1, round(test_fraction * len(ids))), replace=False)
    test = np.isin(episodes, test_ids)
    return ~test, test


def _macro_f1(y: np.ndarray, pred: np.ndarray) -> float:
    from sklearn.metrics import f1_score

    return float(f1_score(y, pred, average="macro", labels=[False, True], zero_division=0))


def probe_layers(
    layers: dict[str, np.ndarray],
    contact: np.ndarray,
    episodes: np.ndarray,
    *,
    reference: np.ndarray | None = None,
    body_names: list[str] | None = None,
    seed: int = 0,
    test_fraction: float = 0.3,
) -> dict[str, dict[str, dict]]:
    """{layer: {body: ProbeResult.as_dict()}} (see the module docstring). ``contact`` (S, B) bool is
    the true contact per sample and body, ``reference`` (S, B) the commanded label, ``episodes`` (S,)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.preprocessing import StandardScaler

    contact = np.asarray(contact, dtype=bool)
    s, b = contact.shape
    check(
        len(episodes) == s and all(len(x) == s for x in layers.values()),
        "probe_layers: every layer, the labels and the episode ids need one row per sample.",
    )
    names = body_names or [f"body_{i}" for i in range(b)]
    train, test = split_by_episode(np.asarray(episodes), test_fraction, seed)
    rng = np.random.default_rng(seed)
    out: dict[str, dict[str, dict]] = {}
    for layer, x in layers.items():
        scaler = StandardScaler().fit(x[train])
        xtr, xte = scaler.transform(x[train]), scaler.transform(x[test])
        out[layer] = {}
        for j in range(b):
            ytr, yte = contact[train, j], contact[test, j]
            if ytr.all() or not ytr.any():  # one class only: nothing to probe
                continue
            fit = LogisticRegression(max_iter=2000, class_weight="balanced").fit(xtr, ytr)
            shuffled = np.mean(
                [
                    _macro_f1(
                        yte,
                        LogisticRegression(max_iter=2000, class_weight="balanced")
                        .fit(xtr, rng.permutation(ytr))
                        .predict(xte),
                    )
                    for _ in range(SHUFFLES)
                ]
            )
            rate = ytr.mean()
            chance = float(np.mean([_macro_f1(yte, rng.random(len(yte)) < rate) for _ in range(20)]))
            ref = None if reference is None else _macro_f1(yte, np.asarray(reference, dtype=bool)[test, j])
            out[layer][names[j]] = ProbeResult(
                f1=_macro_f1(yte, fit.predict(xte)),
                chance=chance,
                reference=ref,
                shuffled=float(shuffled),
                positives_test=int(yte.sum()),
            ).as_dict()
    return out
