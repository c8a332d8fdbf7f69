"""Contact labels derived from a clip's kinematics and object poses.

For every frame the robot and the objects are posed from the clip (``mj_kinematics``), and the
signed distance between each logical contact body (its links' geoms) and each object part (its
geoms) is the smallest ``mj_geomDistance`` over the pairs. A pair is in contact when that distance
falls below ``on_distance`` (default 1 cm) and stays in contact until it rises above
``off_distance`` (hysteresis: no flicker at the threshold); gaps shorter than ``min_frames`` are
closed, then contacts shorter than it are removed. The point on the part nearest the body is kept
per frame, for the contact-distance reward.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from contactmimic.errors import ConfigError, check


@dataclass(frozen=True)
class LabelCfg:
    on_distance: float = 0.01
    off_distance: float = 0.02
    min_frames: int = 3
    """Contacts and gaps shorter than this many frames are removed."""
    search_distance: float = 0.3
    """Distances are computed up to this (farther pairs read as this value)."""

    def __post_init__(self) -> None:
        check(
            0 < self.on_distance <= self.off_distance < self.search_distance,
            "LabelCfg needs 0 < on_distance <= off_distance < search_distance.",
        )
        check(self.min_frames >= 1, f"LabelCfg.min_frames must be >= 1, got {self.min_frames}.")


def hysteresis(distance: np.ndarray, on: float, off: float) -> np.ndarray:
    """(T, ...) bool: on below ``on``, staying on until above ``off``."""
    state = distance[0] < on
    out = np.empty(distance.shape, dtype=bool)
    for t in range(len(distance)):
        state = np.where(state, distance[t] <= off, distance[t] < on)
        out[t] = state
    return out


def _flip_short(x: np.ndarray, value: bool, min_frames: int) -> None:
    """In place: interior runs of ``value`` shorter than ``min_frames`` become ``not value``."""
    change = np.flatnonzero(np.diff(x.astype(np.int8))) + 1
    bounds = np.concatenate([[0], change, [len(x)]])
    for start, stop in itertools.pairwise(bounds):
        if x[start] == value and start > 0 and stop < len(x) and stop - start < min_frames:
            x[start:stop] = not value


def remove_short_runs(labels: np.ndarray, min_frames: int) -> np.ndarray:
    """(T, ...) bool: first gaps shorter than ``min_frames`` inside a contact are closed, then
    contacts shorter than ``min_frames`` are removed; runs touching the clip's ends are kept
    (their true length is unknown)."""
    out = labels.copy()
    flat = out.reshape(len(out), -1)
    for col in range(flat.shape[1]):
        _flip_short(flat[:, col], False, min_frames)
        _flip_short(flat[:, col], True, min_frames)
    return out


def _geom_ids(model: mujoco.MjModel, names: Sequence[str], kind: str) -> list[int]:
    ids = []
    for n in names:
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
        if g < 0:
            raise ConfigError(f"labels: no {kind} geom {n!r} in the model.")
        ids.append(g)
    return ids


def body_geoms(model: mujoco.MjModel, links: Sequence[str]) -> list[int]:
    out = []
    for link in links:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
        if b < 0:
            raise ConfigError(f"labels: no robot link {link!r} in the model.")
        out += [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
    return out


@dataclass(frozen=True)
class ContactGeometry:
    """Per frame and (body, part): the smallest signed distance and the two nearest points."""

    distances: np.ndarray
    """(T, B, P) m, at most the search distance."""
    part_points_w: np.ndarray
    """(T, B, P, 3) the point of the part nearest the body, world frame."""
    body_points_w: np.ndarray
    """(T, B, P, 3) the point of the body nearest the part, world frame."""

    def body_points_in(self, model: mujoco.MjModel, qpos_frames: np.ndarray, frame_links: Sequence[str]) -> np.ndarray:
        """(T, B, P, 3) ``body_points_w`` in the frame of each body's ``frame_links`` link."""
        check(
            len(frame_links) == self.distances.shape[1],
            f"body_points_in: {len(frame_links)} frame links for {self.distances.shape[1]} bodies.",
        )
        ids = []
        for link in frame_links:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
            if b < 0:
                raise ConfigError(f"labels: no robot link {link!r} in the model.")
            ids.append(b)
        data = mujoco.MjData(model)
        out = np.zeros_like(self.body_points_w)
        for i, qpos in enumerate(qpos_frames):
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            for j, b in enumerate(ids):
                rot = data.xmat[b].reshape(3, 3)
                out[i, j] = (self.body_points_w[i, j] - data.xpos[b]) @ rot  # R^T (p - x), row-vector form
        return out


def contact_geometry(
    model: mujoco.MjModel,
    qpos_frames: np.ndarray,
    bodies: Mapping[str, Sequence[str]],
    parts: Mapping[str, Sequence[str]],
    search_distance: float = 0.3,
) -> ContactGeometry:
    """Distances and nearest points of every logical body (its links' geoms) to every part (its
    geoms), for each frame's full ``qpos`` (robot and objects)."""
    data = mujoco.MjData(model)
    body_g = [body_geoms(model, links) for links in bodies.values()]
    part_g = [_geom_ids(model, geoms, "part") for geoms in parts.values()]
    t = len(qpos_frames)
    dist = np.full((t, len(body_g), len(part_g)), search_distance)
    part_points = np.zeros((t, len(body_g), len(part_g), 3))
    body_points = np.zeros((t, len(body_g), len(part_g), 3))
    fromto = np.zeros(6)
    for i, qpos in enumerate(qpos_frames):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        for b, bg in enumerate(body_g):
            for p, pg in enumerate(part_g):
                for g1 in bg:
                    for g2 in pg:
                        d = mujoco.mj_geomDistance(model, data, g1, g2, search_distance, fromto)
                        if d < dist[i, b, p]:
                            dist[i, b, p] = d
                            body_points[i, b, p], part_points[i, b, p] = fromto[:3], fromto[3:]
    return ContactGeometry(distances=dist, part_points_w=part_points, body_points_w=body_points)


def contact_distances(
    model: mujoco.MjModel,
    qpos_frames: np.ndarray,
    bodies: Mapping[str, Sequence[str]],
    parts: Mapping[str, Sequence[str]],
    search_distance: float = 0.3,
) -> tuple[np.ndarray, np.ndarray]:
    """(T, B, P) smallest signed distances and (T, B, P, 3) nearest points on the part (world)."""
    geometry = contact_geometry(model, qpos_frames, bodies, parts, search_distance)
    return geometry.distances, geometry.part_points_w


def derive_labels(distances: np.ndarray, cfg: LabelCfg | None = None) -> np.ndarray:
    """(T, B, P) bool contact labels from (T, B, P) distances."""
    cfg = cfg or LabelCfg()
    return remove_short_runs(hysteresis(distances, cfg.on_distance, cfg.off_distance), cfg.min_frames)
