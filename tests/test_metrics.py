"""Contact metrics on a small case worked out by hand."""

from __future__ import annotations

import math

import pytest
import torch

from contactmimic.contact import contact_impulse, num_bodies_in_contact, score_contacts
from contactmimic.errors import ConfigError


def _case() -> tuple[torch.Tensor, torch.Tensor]:
    # 8 samples x 1 body x 2 parts.
    # part 0: reference 1 1 1 0 0 0 0 0, predicted 1 1 0 1 0 0 0 0 -> tp 2, fn 1, fp 1, tn 4
    # part 1: reference never touches,   predicted only at the last -> tp 0, fn 0, fp 1, tn 7
    ref = torch.tensor([[1, 0], [1, 0], [1, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0]], dtype=torch.bool)
    pred = torch.tensor([[1, 0], [1, 0], [0, 0], [1, 0], [0, 0], [0, 0], [0, 0], [0, 1]], dtype=torch.bool)
    return pred.reshape(8, 1, 2), ref.reshape(8, 1, 2)


def test_rates_worked_out_by_hand():
    scores = score_contacts(*_case())
    assert scores.tp.tolist() == [[2, 0]] and scores.fn.tolist() == [[1, 0]]
    assert scores.fp.tolist() == [[1, 1]] and scores.tn.tolist() == [[4, 7]]
    assert scores.tpr[0, 0].item() == pytest.approx(2 / 3)
    assert scores.tnr[0, 0].item() == pytest.approx(4 / 5)
    assert scores.balanced_accuracy[0, 0].item() == pytest.approx((2 / 3 + 4 / 5) / 2)
    assert scores.precision[0, 0].item() == pytest.approx(2 / 3)
    assert scores.f1[0, 0].item() == pytest.approx(2 * 2 / (2 * 2 + 1 + 1))
    # part 1 never touches in the reference: its TPR is undefined, not 0 or 1
    assert math.isnan(scores.tpr[0, 1].item()) and math.isnan(scores.balanced_accuracy[0, 1].item())
    assert scores.tnr[0, 1].item() == pytest.approx(7 / 8)
    assert scores.precision[0, 1].item() == 0.0 and scores.f1[0, 1].item() == 0.0


def test_leading_axes_are_pooled():
    pred, ref = _case()
    pooled = score_contacts(pred.reshape(2, 4, 1, 2), ref.reshape(2, 4, 1, 2))
    assert torch.equal(pooled.tp, score_contacts(pred, ref).tp)


def test_scored_mask_counts_only_what_it_marks():
    """The four counts against their definitions, sample by sample, on random maps and masks."""
    gen = torch.Generator().manual_seed(0)
    pred, ref, keep = (torch.rand(50, 3, 4, generator=gen) < p for p in (0.4, 0.3, 0.7))
    scores = score_contacts(pred, ref, keep)
    for name, hit in {"tp": pred & ref, "fp": pred & ~ref, "tn": ~pred & ~ref, "fn": ~pred & ref}.items():
        assert torch.equal(getattr(scores, name), (hit & keep).sum(0)), name
    assert int(scores.tp.sum() + scores.fp.sum() + scores.tn.sum() + scores.fn.sum()) == int(keep.sum())


def test_bodies_in_contact_and_impulse():
    labels = torch.zeros(2, 3, 2, dtype=torch.bool)
    labels[0, 0, 1] = labels[0, 2, 0] = labels[0, 2, 1] = True  # world 0: bodies 0 and 2 touch
    assert num_bodies_in_contact(labels).tolist() == [2, 0]
    forces = torch.tensor([2.0, 4.0, 6.0]).reshape(3, 1, 1, 1)  # newtons over three 20 ms steps
    assert contact_impulse(forces, dt=0.02).item() == pytest.approx(0.24)


def test_bad_metric_input():
    pred, ref = _case()
    with pytest.raises(ConfigError, match="shapes differ"):
        score_contacts(pred, ref[:4])
    with pytest.raises(ConfigError, match=r"forces must be \(T, N, B, P\)"):
        contact_impulse(torch.zeros(3, 2), dt=0.02)
