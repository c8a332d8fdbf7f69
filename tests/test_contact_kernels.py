"""The compiled contact-reward passes (``contact.kernels``) against their torch reference formulas,
on random maps and on the empty-denominator cases."""

from __future__ import annotations

import pytest
import torch

from contactmimic.contact.rewards import (
    contact_distance,
    contact_distance_torch,
    label_matching,
    label_matching_torch,
)


def _maps(seed: int, shape=(64, 12, 3), p: float = 0.2) -> torch.Tensor:
    return torch.rand(shape, generator=torch.Generator().manual_seed(seed)) < p


@pytest.mark.parametrize("sparse_lambda", [None, 0.5])
@pytest.mark.parametrize("with_pairs", [False, True])
def test_label_matching_kernel_equals_the_metrics_path(sparse_lambda, with_pairs):
    measured, commanded = _maps(0), _maps(1)
    commanded[:8] = False  # nothing commanded: TPR counts as 1
    commanded[8:12], measured[8:12] = True, True  # everything commanded and made: FPR counts as 0
    measured[12:16] = False
    pairs = _maps(2, (12, 3), 0.3) if with_pairs else None
    fast = label_matching(measured, commanded, sparse_lambda=sparse_lambda, pairs=pairs)
    slow = label_matching_torch(measured, commanded, sparse_lambda=sparse_lambda, pairs=pairs)
    assert fast.dtype == slow.dtype == torch.float32
    torch.testing.assert_close(fast, slow, rtol=0, atol=1e-6)
    assert fast[8:12].tolist() == [1.0] * 4  # every pair commanded and made: perfect


def test_label_matching_kernel_takes_the_torch_path_for_gradients():
    measured = _maps(0).float().requires_grad_()
    out = label_matching(measured, _maps(1))
    torch.testing.assert_close(out, label_matching_torch(measured.detach(), _maps(1)))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_contact_distance_kernel_equals_the_torch_formula(dtype):
    g = torch.Generator().manual_seed(3)
    to_reference = torch.rand((64, 12, 3), generator=g, dtype=dtype) * 0.5
    to_part = torch.rand((64, 12, 3), generator=g, dtype=dtype) * 0.1  # many within the 5 cm margin
    commanded = _maps(4)
    commanded[:5] = False  # no commanded pair: the pull is 0, the penalty counts every pair
    fast = contact_distance(to_reference, to_part, commanded, sigma=0.2, margin=0.05, penalty=1.0)
    slow = contact_distance_torch(to_reference, to_part, commanded, sigma=0.2, margin=0.05, penalty=1.0)
    assert fast.dtype == slow.dtype == dtype
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-5)
