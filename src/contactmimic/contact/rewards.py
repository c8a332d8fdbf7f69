"""CONTACTMimic's contact rewards, as pure functions of label maps and distances (N, B, P), so they
can be checked by hand and reused by any task.

- **label matching** r_lm = (TPR + TNR) / 2 over the (body, part) pairs of each world, with the
  sparse variant TPR - lambda FPR for motions with few contacts. Where a world has no commanded
  contact (TPR undefined) its TPR counts as 1, and where every pair is commanded its TNR counts as
  1 (FPR as 0): nothing could have been done differently there. ``pairs`` (B, P) bool (the tracking
  task passes the pairs its clip ever puts in contact) scores those, the commanded and the touched
  pairs only: over all B x P pairs, a world with one commanded pair among 24 prices a false contact
  at 1/24 of a missed one, and a policy then touches whatever its command says (docs/humanoid.md).
- **contact distance** r_cd = mean over commanded pairs of exp(-d^2 / sigma^2), d the distance from
  the body to its reference contact point on the part, minus ``penalty`` x (margin - d') for every
  non-commanded pair whose body comes within ``margin`` of the part (d' its distance), summed.
"""

from __future__ import annotations

import torch

from contactmimic.contact import kernels
from contactmimic.contact.metrics import score_contacts
from contactmimic.errors import check


def label_matching(
    measured: torch.Tensor,
    commanded: torch.Tensor,
    *,
    sparse_lambda: float | None = None,
    pairs: torch.Tensor | None = None,
) -> torch.Tensor:
    """(N,) r_lm of bool maps (N, B, P); ``sparse_lambda`` switches to TPR - lambda FPR. With
    ``pairs`` (B, P) bool (the motion's pairs), each world scores those pairs, the pairs it is
    commanded and every pair it touches: the pairs left out are the ones nothing asked for and
    nothing touched, whose true negatives would only dilute a false contact. Scored by
    ``contact.metrics`` (the evaluation's implementation), per world over its pairs; on CPU by
    ``contact.kernels``' compiled pass, tested equal to it."""
    if pairs is not None:
        check(
            tuple(pairs.shape) == tuple(measured.shape[1:]),
            f"label_matching: pairs must have shape {tuple(measured.shape[1:])}, got {tuple(pairs.shape)}.",
        )
    if kernels.usable(measured, commanded, *(() if pairs is None else (pairs,))):
        return kernels.label_matching(measured, commanded, pairs, sparse_lambda)
    return label_matching_torch(measured, commanded, sparse_lambda=sparse_lambda, pairs=pairs)


def label_matching_torch(
    measured: torch.Tensor,
    commanded: torch.Tensor,
    *,
    sparse_lambda: float | None = None,
    pairs: torch.Tensor | None = None,
) -> torch.Tensor:
    """``label_matching`` in torch operations through ``contact.metrics.score_contacts``: the
    reference of the compiled pass, and the path off the CPU."""
    scored = None
    if pairs is not None:
        scored = pairs.to(measured.device).bool()[None] | measured.bool() | commanded.bool()
        scored = scored.flatten(1).T[..., None]
    # the pairs on the leading axis, the worlds as the scored axis: (B * P, N, 1) -> scores (N, 1)
    scores = score_contacts(measured.flatten(1).T[..., None], commanded.flatten(1).T[..., None], scored)
    tpr = torch.nan_to_num(scores.tpr[:, 0], nan=1.0).float()  # nothing commanded: nothing to miss
    fpr = torch.nan_to_num(1.0 - scores.tnr[:, 0], nan=0.0).float()  # everything commanded: nothing to avoid
    if sparse_lambda is not None:
        return tpr - sparse_lambda * fpr
    return 0.5 * (tpr + (1 - fpr))


def contact_distance(
    to_reference: torch.Tensor,
    to_part: torch.Tensor,
    commanded: torch.Tensor,
    *,
    sigma: float = 0.2,
    margin: float = 0.05,
    penalty: float = 1.0,
) -> torch.Tensor:
    """(N,) r_cd. ``to_reference`` (N, B, P): distance of each body to its reference contact point
    on the part; ``to_part`` (N, B, P): distance of each body to the part; ``commanded`` (N, B, P) bool.
    On CPU one compiled pass (``contact.kernels``), tested equal to ``contact_distance_torch``."""
    if kernels.usable(to_reference, to_part, commanded):
        return kernels.contact_distance(to_reference, to_part, commanded, sigma, margin, penalty)
    return contact_distance_torch(to_reference, to_part, commanded, sigma=sigma, margin=margin, penalty=penalty)


def contact_distance_torch(
    to_reference: torch.Tensor,
    to_part: torch.Tensor,
    commanded: torch.Tensor,
    *,
    sigma: float = 0.2,
    margin: float = 0.05,
    penalty: float = 1.0,
) -> torch.Tensor:
    """``contact_distance`` in torch operations (the compiled pass's reference; off the CPU)."""
    c = commanded.float()
    pull = (torch.exp(-to_reference.square() / sigma**2) * c).flatten(1).sum(1) / c.flatten(1).sum(1).clamp(min=1)
    close = (margin - to_part).clamp(min=0) * (1 - c)
    return pull - penalty * close.flatten(1).sum(1)
