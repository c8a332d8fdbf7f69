"""Compiled CPU passes of the contact rewards (``contact.rewards``), one call per step each.

Why compiled: at the tracking task's sizes (64 worlds x 36 pairs) the torch formulas of label
matching cost about 55 small operations a step (~0.25 ms here, each op's fixed cost dominating the
arithmetic) and the contact distance about 20; one numba pass over the same memory costs a few
microseconds. The torch formulas stay the reference and the path for other devices and for
tensors that need gradients; tests/test_contact_kernels.py checks both give the same values,
including the rules for empty denominators (no commanded contact: TPR counts as 1; every pair
commanded: FPR counts as 0), which the torch path takes from ``contact.metrics``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import torch


def usable(*tensors: torch.Tensor) -> bool:
    """Whether the compiled passes can take these tensors: all on CPU, none needing gradients."""
    return all(t.device.type == "cpu" and not t.requires_grad for t in tensors)


def label_matching(
    measured: torch.Tensor, commanded: torch.Tensor, pairs: torch.Tensor | None, sparse_lambda: float | None
) -> torch.Tensor:
    """(N,) float32 r_lm as ``contact.rewards.label_matching``, from (N, B, P) bool maps and
    optional (B, P) bool scored pairs."""
    n = measured.shape[0]
    m = np.ascontiguousarray(measured.reshape(n, -1).numpy(), dtype=np.bool_)
    c = np.ascontiguousarray(commanded.reshape(n, -1).numpy(), dtype=np.bool_)
    scored = (
        np.ones(m.shape[1], np.bool_)
        if pairs is None
        else np.ascontiguousarray(pairs.reshape(-1).numpy(), dtype=np.bool_)
    )
    out = np.empty(n, np.float32)
    _label_matching(
        m,
        c,
        scored,
        pairs is None,
        0.0 if sparse_lambda is None else float(sparse_lambda),
        sparse_lambda is not None,
        out,
    )
    return torch.from_numpy(out)


def contact_distance(
    to_reference: torch.Tensor,
    to_part: torch.Tensor,
    commanded: torch.Tensor,
    sigma: float,
    margin: float,
    penalty: float,
) -> torch.Tensor:
    """(N,) r_cd (float32, or float64 from float64 distances) as ``contact.rewards.contact_distance``,
    from (N, B, P) tensors."""
    n = commanded.shape[0]
    ref = np.ascontiguousarray(to_reference.reshape(n, -1).numpy())
    part = np.ascontiguousarray(to_part.reshape(n, -1).numpy())
    c = np.ascontiguousarray(commanded.reshape(n, -1).numpy(), dtype=np.bool_)
    out = np.empty(n, np.result_type(ref.dtype, part.dtype, np.float32))  # the torch formulas' dtype
    _contact_distance(ref, part, c, float(sigma), float(margin), float(penalty), out)
    return torch.from_numpy(out)


@numba.njit(cache=True)
def _label_matching(measured, commanded, pairs, all_pairs, lam, sparse, out):  # pragma: no cover - compiled
    """Per world: the confusion counts over its scored pairs (``pairs``, the commanded and the
    touched ones; every pair with ``all_pairs``), then (TPR + TNR) / 2 or TPR - lam FPR."""
    n, k_pairs = measured.shape
    for i in range(n):
        tp = fp = tn = fn = 0
        for k in range(k_pairs):
            m, c = measured[i, k], commanded[i, k]
            if not (all_pairs or pairs[k] or m or c):
                continue
            if m and c:
                tp += 1
            elif m:
                fp += 1
            elif c:
                fn += 1
            else:
                tn += 1
        tpr = np.float32(tp / (tp + fn)) if tp + fn > 0 else np.float32(1.0)
        fpr = np.float32(1.0 - tn / (tn + fp)) if tn + fp > 0 else np.float32(0.0)
        if sparse:
            out[i] = tpr - np.float32(lam) * fpr
        else:
            out[i] = np.float32(0.5) * (tpr + (np.float32(1.0) - fpr))


@numba.njit(cache=True)
def _contact_distance(to_reference, to_part, commanded, sigma, margin, penalty, out):  # pragma: no cover
    """Per world: the mean Gaussian pull over commanded pairs minus the summed margin penalty of
    the others."""
    n, k_pairs = commanded.shape
    inv = 1.0 / (sigma * sigma)
    for i in range(n):
        pull, count, close = 0.0, 0, 0.0
        for k in range(k_pairs):
            if commanded[i, k]:
                d = to_reference[i, k]
                pull += math.exp(-d * d * inv)
                count += 1
            else:
                gap = margin - to_part[i, k]
                if gap > 0.0:
                    close += gap
        out[i] = pull / max(count, 1) - penalty * close


def undesired_link_contacts(
    sensordata: torch.Tensor,
    force_cols: np.ndarray,
    body_of_link: np.ndarray,
    command: torch.Tensor | None,
    threshold: float,
) -> torch.Tensor:
    """(N,) float32: how many links press anything harder than ``threshold`` N, leaving out a link
    whose logical body (``body_of_link``, (L,) int; B for none) is commanded to touch some part.
    ``force_cols`` (L, 3) int: each link sensor's force columns in ``sensordata`` (N, S)."""
    n = sensordata.shape[0]
    cmd = np.zeros((n, 1, 1), np.bool_) if command is None else np.ascontiguousarray(command.numpy(), dtype=np.bool_)
    out = np.empty(n, np.float32)
    _undesired_link_contacts(sensordata.numpy(), force_cols, body_of_link, cmd, float(threshold) ** 2, out)
    return torch.from_numpy(out)


@numba.njit(cache=True)
def _undesired_link_contacts(sensordata, force_cols, body_of_link, command, threshold_sq, out):  # pragma: no cover
    n, num_links = sensordata.shape[0], force_cols.shape[0]
    num_bodies, num_parts = command.shape[1], command.shape[2]
    for i in range(n):
        count = 0
        for link in range(num_links):
            f0 = sensordata[i, force_cols[link, 0]]
            f1 = sensordata[i, force_cols[link, 1]]
            f2 = sensordata[i, force_cols[link, 2]]
            if f0 * f0 + f1 * f1 + f2 * f2 <= threshold_sq:
                continue
            body = body_of_link[link]
            wanted = False
            if body < num_bodies:
                for p in range(num_parts):
                    wanted = wanted or command[i, body, p]
            if not wanted:
                count += 1
        out[i] = count
