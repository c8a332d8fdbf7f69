"""Contact metrics against reference labels: the same code scores training and evaluation.

Rates are computed per (body, part) pair over every sample on the leading axes. A rate whose
denominator is zero (e.g. TPR of a pair that is never in contact in the reference) is NaN, not 0
or 1, so it cannot silently flatter or punish a method; aggregate with ``nanmean``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from contactmimic.errors import check


@dataclass(frozen=True)
class ContactScores:
    """Per-pair scores, each ``(B, P)``; counts are summed over every leading axis."""

    tp: torch.Tensor
    fp: torch.Tensor
    tn: torch.Tensor
    fn: torch.Tensor

    @staticmethod
    def _ratio(num: torch.Tensor, den: torch.Tensor) -> torch.Tensor:
        num, den = num.double(), den.double()
        return torch.where(den > 0, num / den.clamp_min(1), torch.full_like(num, float("nan")))

    @property
    def tpr(self) -> torch.Tensor:
        """True-positive rate (= recall): tp / (tp + fn)."""
        return self._ratio(self.tp, self.tp + self.fn)

    @property
    def tnr(self) -> torch.Tensor:
        """True-negative rate: tn / (tn + fp)."""
        return self._ratio(self.tn, self.tn + self.fp)

    @property
    def recall(self) -> torch.Tensor:
        return self.tpr

    @property
    def precision(self) -> torch.Tensor:
        """tp / (tp + fp)."""
        return self._ratio(self.tp, self.tp + self.fp)

    @property
    def balanced_accuracy(self) -> torch.Tensor:
        """(TPR + TNR) / 2."""
        return (self.tpr + self.tnr) / 2

    @property
    def f1(self) -> torch.Tensor:
        """2 tp / (2 tp + fp + fn)."""
        return self._ratio(2 * self.tp, 2 * self.tp + self.fp + self.fn)

    def as_dict(self) -> dict[str, list]:
        keys = ("tpr", "tnr", "balanced_accuracy", "precision", "recall", "f1")
        return {k: getattr(self, k).tolist() for k in keys}


def score_contacts(
    predicted: torch.Tensor, reference: torch.Tensor, scored: torch.Tensor | None = None
) -> ContactScores:
    """Score ``predicted`` against ``reference`` label maps of equal shape ``(..., B, P)``; with
    ``scored`` (same shape, bool) only the samples it marks are counted."""
    check(
        predicted.shape == reference.shape,
        f"score_contacts: shapes differ, predicted {tuple(predicted.shape)} vs reference {tuple(reference.shape)}.",
    )
    check(predicted.dim() >= 2, "score_contacts: label maps must have at least the (B, P) axes.")
    pred, ref = predicted.bool().flatten(0, -3), reference.bool().flatten(0, -3)  # (S, B, P)
    if scored is None:
        keep = torch.ones_like(pred)
    else:
        check(
            scored.shape == predicted.shape,
            f"score_contacts: scored must have shape {tuple(predicted.shape)}, got {tuple(scored.shape)}.",
        )
        keep = scored.bool().flatten(0, -3)
    pred = pred & keep  # the other counts from tp and the margins: the reward runs this every step
    tp, predicted_on, reference_on = (pred & ref).sum(0), pred.sum(0), (ref & keep).sum(0)
    fp, fn = predicted_on - tp, reference_on - tp
    return ContactScores(tp=tp, fp=fp, tn=keep.sum(0) - tp - fp - fn, fn=fn)


def num_bodies_in_contact(labels: torch.Tensor) -> torch.Tensor:
    """(...,) how many logical bodies touch any part, from labels ``(..., B, P)``."""
    return labels.bool().any(dim=-1).sum(dim=-1)


def contact_impulse(forces: torch.Tensor, dt: float) -> torch.Tensor:
    """(N, B, P) impulse (N s): contact force ``(T, N, B, P)`` times ``dt`` summed over time."""
    check(dt > 0, f"contact_impulse: dt must be > 0, got {dt}.")
    check(forces.dim() == 4, f"contact_impulse: forces must be (T, N, B, P), got {tuple(forces.shape)}.")
    return forces.sum(dim=0) * dt
