"""What a motion is asked to do, before any IK: keyframes of robot sites over time (``Key``,
``Track``), the props and where they are (``PlacedProp``), which contact bodies touch which prop
parts when (``ContactWindow``), all gathered in a ``MotionSpec`` that ``authoring.author`` solves.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from contactmimic.assets.g1.bodies import CONTACT_BODIES
from contactmimic.assets.props import PropCfg, part_geoms, part_name
from contactmimic.errors import ConfigError, check
from contactmimic.quat import slerp

FPS = 50.0
"""Frames per second of an authored clip."""
CONTACT_DEPTH = 0.006
"""How far (m) a commanded contact's geom surface is placed inside the part."""


@dataclass(frozen=True)
class Key:
    """A keyframe: at ``t`` seconds, the site at ``pos`` (world) and, if given, rotated by ``quat``.
    ``pos=None`` (tracks with a ``start`` only): where the site was when the track started."""

    t: float
    pos: tuple[float, float, float] | None
    quat: tuple[float, float, float, float] | None = None
    ease: bool = True
    """The segment ending at this key: minimum-jerk (starts and stops at rest) or, False, linear (for
    paths given by dense keys, such as a wiping circle)."""


@dataclass(frozen=True)
class Track:
    """Keyframes of one site; between keys, minimum-jerk interpolation; before the first and after
    the last, held."""

    site: str
    keys: tuple[Key, ...]
    position_cost: float = 1.0
    orientation_cost: float = 0.0
    start: float | None = None
    """If set, the track is off (the site moves freely under the posture task) until ``start``; then
    it begins from where the site is, which keys with ``pos=None`` stand for (so a hand leaves its
    resting pose and comes back to it without the spec knowing that pose)."""

    def __post_init__(self) -> None:
        check(len(self.keys) >= 1, f"track {self.site!r} needs at least one key.")
        if self.start is None:
            check(all(k.pos is not None for k in self.keys), f"track {self.site!r}: pos=None needs a start time.")
        else:
            check(self.start <= self.keys[0].t, f"track {self.site!r}: start must not follow the first key.")
        times = [k.t for k in self.keys]
        check(
            all(b > a for a, b in itertools.pairwise(times)),
            f"track {self.site!r}: key times must increase, got {times}.",
        )
        oriented = [k.quat is not None for k in self.keys]
        check(all(oriented) or not any(oriented), f"track {self.site!r}: give every key a quat, or none.")

    @property
    def oriented(self) -> bool:
        return self.keys[0].quat is not None

    def resolved(self, start_pos: np.ndarray) -> Track:
        """The track beginning at ``start_pos`` at its start time (``pos=None`` keys filled in)."""
        fill = tuple(float(v) for v in start_pos)
        keys = tuple(dataclasses.replace(k, pos=fill if k.pos is None else k.pos) for k in self.keys)
        if self.start < keys[0].t:
            keys = (dataclasses.replace(keys[0], t=self.start, pos=fill), *keys)
        return dataclasses.replace(self, keys=keys, start=None)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(T, 3) positions and (T, 4) quats (or None) at times ``t``."""
        if self.start is not None:
            raise ConfigError(f"track {self.site!r} starts from the solved pose: resolve it first.")
        times = np.array([k.t for k in self.keys])
        pos = np.array([k.pos for k in self.keys], dtype=float)
        seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
        nxt = np.minimum(seg + 1, len(times) - 1)
        span = np.where(nxt > seg, times[nxt] - times[seg], 1.0)
        s = np.clip((t - times[seg]) / span, 0.0, 1.0)
        ease = np.array([k.ease for k in self.keys])[nxt]
        s = np.where(nxt > seg, np.where(ease, s**3 * (10 - 15 * s + 6 * s * s), s), 0.0)
        out_pos = pos[seg] + s[:, None] * (pos[nxt] - pos[seg])
        if not self.oriented:
            return out_pos, None
        quat = np.array([k.quat for k in self.keys], dtype=float)
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        out_quat = np.stack([slerp(quat[a], quat[b], np.array([w]))[0] for a, b, w in zip(seg, nxt, s, strict=True)])
        return out_pos, out_quat


@dataclass(frozen=True)
class ContactWindow:
    """Contact body ``body`` (``CONTACT_BODIES``) touches scene part ``part`` from ``start`` to ``end`` s."""

    body: str
    part: str
    start: float
    end: float

    def __post_init__(self) -> None:
        if self.body not in CONTACT_BODIES:
            raise ConfigError(f"contact window: unknown body {self.body!r}; bodies: {list(CONTACT_BODIES)}.")
        check(self.end > self.start, f"contact window {self.body}-{self.part}: end must follow start.")


@dataclass(frozen=True)
class PlacedProp:
    """A prop and its pose: fixed (``keys`` of one entry) or moving (a free prop's pose over time; the
    keys' ``pos`` is the prop frame's origin)."""

    cfg: PropCfg
    keys: tuple[Key, ...]

    def track(self) -> Track:
        keys = tuple(k if k.quat is not None else dataclasses.replace(k, quat=(1.0, 0.0, 0.0, 0.0)) for k in self.keys)
        return Track(site=self.cfg.body_name, keys=keys)


@dataclass(frozen=True)
class MotionSpec:
    name: str
    description: str
    duration: float
    props: tuple[PlacedProp, ...]
    tracks: tuple[Track, ...]
    contacts: tuple[ContactWindow, ...] = ()
    posture: dict[str, float] = field(default_factory=dict)
    """Joint name -> value for the posture task's target (others: the home pose)."""
    posture_cost: float = 0.05
    balance: bool = True
    """Whether the IK pulls the CoM over the support (``authoring.balanced_com``)."""

    def __post_init__(self) -> None:
        check(self.duration > 0, f"motion {self.name!r}: duration must be > 0.")
        parts = set(scene_part_names([p.cfg for p in self.props]))
        for w in self.contacts:
            if w.part not in parts:
                raise ConfigError(
                    f"motion {self.name!r}: contact window part {w.part!r} is not a scene part; parts: {sorted(parts)}."
                )

    @property
    def num_frames(self) -> int:
        return round(self.duration * FPS) + 1

    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / FPS

    def commanded(self, t: float) -> frozenset[tuple[str, str]]:
        return frozenset((w.body, w.part) for w in self.contacts if w.start <= t <= w.end)


def scene_part_names(props: Sequence[PropCfg]) -> list[str]:
    """Scene part names as ``scene.scene_parts`` names them."""
    return [part_name(p.body_name, part, num_props=len(props)) for p in props for part in part_geoms(p)]
