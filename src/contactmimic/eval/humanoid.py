"""Metrics of CONTACTMimic episodes, on recorded arrays (one episode: T control steps).

All take plain arrays so they are checked on hand-built trajectories; the recorder that fills them
from a running env lives with the evaluation protocol. Shapes: ``commanded`` and ``measured``
(T, B, P) bool (contact bodies x scene parts), ``forces`` (T, B, P) N (net contact-force norm per
body and part, as the contact sensors report it), ``torques`` (T, J) N m, body positions (T, K, 3) m.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from contactmimic.contact.metrics import score_contacts
from contactmimic.errors import check

KEY_JOINT_WORDS = ("hip", "knee", "shoulder", "elbow")
"""Joints whose names contain one of these are the key joints of the mean-torque metric."""


def contact_bodies_made(commanded: np.ndarray, measured: np.ndarray) -> int:
    """How many distinct commanded (body, part) pairs were actually made at some step while commanded."""
    _same(commanded, measured)
    return int((commanded & measured).any(axis=0).sum())


def contact_impulse(forces: np.ndarray, dt: float) -> np.ndarray:
    """(B,) summed contact force x dt on the objects (all parts), per body (N s)."""
    check(dt > 0, f"contact_impulse: dt must be > 0, got {dt}.")
    return forces.sum(axis=(0, 2)) * dt


def key_joint_names(joint_names: Sequence[str]) -> list[str]:
    return [j for j in joint_names if any(w in j for w in KEY_JOINT_WORDS)]


def mean_key_joint_torque(torques: np.ndarray, joint_names: Sequence[str]) -> float:
    """Mean |torque| (N m) over the key joints (hips, knees, shoulders, elbows) and steps."""
    check(torques.shape[-1] == len(joint_names), f"torques have {torques.shape[-1]} joints, names {len(joint_names)}.")
    cols = [i for i, j in enumerate(joint_names) if j in key_joint_names(joint_names)]
    check(bool(cols), f"no key joint among {list(joint_names)}.")
    return float(np.abs(torques[:, cols]).mean())


def mpjpe(body_pos: np.ndarray, reference_pos: np.ndarray, root: int = 0) -> tuple[float, float]:
    """(global, root-relative) mean per-joint position error in mm; root-relative subtracts each
    frame's root body position from both."""
    _same(body_pos, reference_pos)
    glob = np.linalg.norm(body_pos - reference_pos, axis=-1).mean()
    rel = np.linalg.norm(_root_relative_offset(body_pos, reference_pos, root), axis=-1).mean()
    return float(glob * 1000.0), float(rel * 1000.0)


def _root_relative_offset(body_pos: np.ndarray, reference_pos: np.ndarray, root: int) -> np.ndarray:
    """(T, K, 3) each body's offset from the root, the body's minus the reference's."""
    return (body_pos - body_pos[:, root : root + 1]) - (reference_pos - reference_pos[:, root : root + 1])


def root_relative_error_by_body(body_pos: np.ndarray, reference_pos: np.ndarray, root: int = 0) -> np.ndarray:
    """(K,) the root-relative position error of each tracked body (m), mean over steps: the
    per-body terms whose mean is ``mpjpe``'s root-relative figure (the root's own entry is 0)."""
    _same(body_pos, reference_pos)
    return np.linalg.norm(_root_relative_offset(body_pos, reference_pos, root), axis=-1).mean(axis=0)


def yaw_alignment(body_pos: np.ndarray, reference_pos: np.ndarray, root: int = 0) -> np.ndarray:
    """(T,) per step, the rotation about the vertical (rad) that best maps the body's root-relative
    positions onto the reference's in the horizontal plane (least squares, closed form:
    atan2(sum a x b, sum a . b) over the bodies' xy offsets)."""
    _same(body_pos, reference_pos)
    a = (body_pos - body_pos[:, root : root + 1])[..., :2]
    b = (reference_pos - reference_pos[:, root : root + 1])[..., :2]
    cross = (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]).sum(axis=1)
    dot = (a * b).sum(axis=(1, 2))
    return np.arctan2(cross, dot)


def yaw_aligned_root_error(body_pos: np.ndarray, reference_pos: np.ndarray, root: int = 0) -> float:
    """Root-relative MPJPE (mm) after each step's body is turned about the vertical by
    ``yaw_alignment``: the posture's error with the heading's taken out. The gap to ``mpjpe``'s
    root-relative figure is what a heading off the reference's costs (at 0.5 m from the pelvis,
    10 degrees of yaw alone is 87 mm); the usual root-relative figure, kept as the headline, charges
    both."""
    theta = yaw_alignment(body_pos, reference_pos, root)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    rel = body_pos - body_pos[:, root : root + 1]
    x, y = rel[..., 0], rel[..., 1]
    turned = np.stack([c * x - s * y, s * x + c * y, rel[..., 2]], axis=-1)
    ref = reference_pos - reference_pos[:, root : root + 1]
    return float(np.linalg.norm(turned - ref, axis=-1).mean() * 1000.0)


def axis_yaw_offset(body_pos: np.ndarray, reference_pos: np.ndarray, a: int, b: int) -> np.ndarray:
    """(T,) per step, the signed angle (rad) about the vertical from the reference's horizontal axis
    a -> b to the body's (bodies ``a`` and ``b`` of the K tracked): with the two hip links, the
    pelvis's heading against the reference's, which a whole-body fit (``yaw_alignment``) hides when
    the waist turns the upper body back."""
    _same(body_pos, reference_pos)
    u = body_pos[:, b, :2] - body_pos[:, a, :2]
    v = reference_pos[:, b, :2] - reference_pos[:, a, :2]
    return np.arctan2(v[:, 0] * u[:, 1] - v[:, 1] * u[:, 0], (u * v).sum(axis=1))


def object_displacement(object_pos: np.ndarray) -> np.ndarray:
    """(O,) how far (m) each object ended from where it started."""
    return np.linalg.norm(object_pos[-1] - object_pos[0], axis=-1)


def object_lift(object_pos: np.ndarray) -> np.ndarray:
    """(O,) the most (m) each object rose above its starting height during the episode. A box lifted
    and put back ends where it started (displacement about 0); its lift says it left the table."""
    return np.max(object_pos[..., 2] - object_pos[:1, :, 2], axis=0)


def contact_precision_recall_f1(commanded: np.ndarray, measured: np.ndarray) -> dict[str, np.ndarray]:
    """Per body (B,), over steps and parts: precision = made and commanded / made, recall = made and
    commanded / commanded, F1 their harmonic mean. NaN where undefined (nothing made / commanded)."""
    _same(commanded, measured)
    # scored by ``contact.metrics`` (the rewards' implementation): steps and parts on the leading
    # axes, the bodies as the scored axis: (T, P, B, 1) -> scores (B, 1)
    as_pairs = lambda x: torch.from_numpy(np.ascontiguousarray(x.transpose(0, 2, 1)))[..., None]  # noqa: E731
    scores = score_contacts(as_pairs(measured), as_pairs(commanded))
    precision, recall = scores.precision[:, 0].numpy(), scores.recall[:, 0].numpy()
    undefined = np.isnan(precision) | np.isnan(recall) | (precision + recall == 0)  # as the harmonic mean's
    f1 = np.where(undefined, np.nan, scores.f1[:, 0].numpy())
    return {"precision": precision, "recall": recall, "f1": f1}


def termination_rate(terminated: Sequence[bool]) -> float:
    """Fraction of episodes that ended by a termination (a fall), not by the clip's end."""
    check(len(terminated) > 0, "termination_rate: no episodes.")
    return float(np.mean(np.asarray(terminated, dtype=float)))


def joint_jerk(joint_pos: np.ndarray, dt: float) -> float:
    """Mean |third time derivative| of the joint positions (rad/s^3), by finite differences."""
    check(dt > 0 and len(joint_pos) >= 4, "joint_jerk: needs dt > 0 and at least 4 steps.")
    return float(np.abs(np.diff(joint_pos, n=3, axis=0)).mean() / dt**3)


def _same(a: np.ndarray, b: np.ndarray) -> None:
    check(a.shape == b.shape, f"shapes differ: {a.shape} vs {b.shape}.")
