"""The motion command's per-step clock and contact command as compiled CPU passes.

Every step each world's frame moves one on (worlds standing still stay, every world stops at its
clip's last frame) and the contact command is rebuilt from the clip's labels at that frame, with
the world's flipped pairs inverted and its forced-off pairs cleared. Why compiled: in torch that is
about 14 small operations a step (5-10 us each here, against a few hundred nanoseconds of
arithmetic), and the command publishes again at every reset. On other devices the motion command
runs the same formulas in torch (``MotionCommand.step`` / ``_publish``); tests check both agree.
"""

from __future__ import annotations

import numba
import torch


def advance(time: torch.Tensor, offset: torch.Tensor, stand_still: torch.Tensor, num_frames: int) -> None:
    """In place: ``time`` (N,) long one frame on within each world's clip (from ``offset``, clamped
    at its last frame), except where ``stand_still`` (N,) bool."""
    _advance(time.numpy(), offset.numpy(), stand_still.numpy(), num_frames)


def publish(
    out: torch.Tensor,
    labels: torch.Tensor,
    time: torch.Tensor,
    offset: torch.Tensor,
    label_offset: torch.Tensor,
    flip: torch.Tensor,
    off: torch.Tensor,
) -> None:
    """In place: ``out`` (N, B, P) bool = ``(labels[frame] ^ flip) & ~off`` with labels (F, B, P) and
    each world's label frame ``label_offset + time - offset`` (N,) long."""
    _publish(out.numpy(), labels.numpy(), time.numpy(), offset.numpy(), label_offset.numpy(), flip.numpy(), off.numpy())


@numba.njit(cache=True)
def _advance(time, offset, stand_still, num_frames):  # pragma: no cover - compiled
    for i in range(time.shape[0]):
        step = 0 if stand_still[i] else 1
        time[i] = offset[i] + min(time[i] - offset[i] + step, num_frames - 1)


@numba.njit(cache=True)
def _publish(out, labels, time, offset, label_offset, flip, off):  # pragma: no cover - compiled
    n, b, p = out.shape
    for i in range(n):
        f = label_offset[i] + time[i] - offset[i]
        for j in range(b):
            for k in range(p):
                out[i, j, k] = (labels[f, j, k] != flip[i, j, k]) and not off[i, j, k]
