"""The motion clip: a versioned, self-describing ``.npz`` of a robot motion (and the objects it
interacts with), the one format every other part of the project reads.

Arrays (T frames at ``fps``; quaternions wxyz, world frame, SI units):

    root_pos (T, 3), root_quat (T, 4)
    joint_pos (T, J), joint_vel (T, J)                     in the order of ``joint_names``
    body_pos_w (T, B, 3), body_quat_w (T, B, 4)            in the order of ``body_names``
    body_lin_vel_w (T, B, 3), body_ang_vel_w (T, B, 3)
    object_pos_w (T, O, 3), object_quat_w (T, O, 4)        ``object_names`` (O may be 0)
    contact_labels (T, C, P) bool                          ``contact_body_names`` x ``part_names``
    contact_points_w (T, C, P, 3)                          optional: the point of the part nearest
                                                           the body (world frame; fixed objects)
    contact_points_b (T, C, P, 3)                          optional: the point of the body nearest
                                                           the part, in the frame of the body's
                                                           ``contact_frame_links`` link

plus ``schema_version``, ``quat_order`` ("wxyz"), ``source``, ``license`` and, optionally,
``object_geometry`` (per object name, the parameters that rebuild it, e.g. a parametric prop's
kind and dimensions: what a task needs to put the object in its scene). Readers map by name,
never by position (``joint_index``); validation rejects non-unit quaternions (the usual sign of
xyzw data read as wxyz), non-finite values, inconsistent shapes and names the robot lacks, each
with a message that says which.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from contactmimic.atomic import replacing
from contactmimic.errors import ConfigError, reading

SCHEMA_VERSION = 1
QUAT_ORDER = "wxyz"
UNIT_TOLERANCE = 1e-3
ARRAYS = (
    "root_pos",
    "root_quat",
    "joint_pos",
    "joint_vel",
    "body_pos_w",
    "body_quat_w",
    "body_lin_vel_w",
    "body_ang_vel_w",
    "object_pos_w",
    "object_quat_w",
    "contact_labels",
    "contact_points_w",
    "contact_points_b",
)
OPTIONAL_ARRAYS = ("contact_points_w", "contact_points_b")
"""Arrays a file may lack (written by earlier versions of the same schema); they load as empty."""


def _empty(*shape: int) -> np.ndarray:
    return np.zeros(shape)


@dataclass(frozen=True)
class MotionClip:
    fps: float
    joint_names: tuple[str, ...]
    body_names: tuple[str, ...]
    root_pos: np.ndarray
    root_quat: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    body_pos_w: np.ndarray
    body_quat_w: np.ndarray
    body_lin_vel_w: np.ndarray
    body_ang_vel_w: np.ndarray
    object_names: tuple[str, ...] = ()
    object_pos_w: np.ndarray = field(default_factory=lambda: _empty(0, 0, 3))
    object_quat_w: np.ndarray = field(default_factory=lambda: _empty(0, 0, 4))
    contact_body_names: tuple[str, ...] = ()
    part_names: tuple[str, ...] = ()
    contact_labels: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0), dtype=bool))
    object_geometry: dict = field(default_factory=dict)
    """Object name -> JSON-serialisable parameters that rebuild the object (e.g. a prop's kind and sizes)."""
    contact_frame_links: tuple[str, ...] = ()
    """Per contact body, the robot link whose frame holds ``contact_points_b`` (empty without points)."""
    contact_points_w: np.ndarray = field(default_factory=lambda: _empty(0, 0, 0, 3))
    contact_points_b: np.ndarray = field(default_factory=lambda: _empty(0, 0, 0, 3))
    source: str = ""
    license: str = ""

    @property
    def num_frames(self) -> int:
        return int(self.root_pos.shape[0])

    @property
    def duration(self) -> float:
        return (self.num_frames - 1) / self.fps

    def joint_index(self, names) -> np.ndarray:
        """Columns of ``names`` in ``joint_pos`` (mapping by name)."""
        missing = [n for n in names if n not in self.joint_names]
        if missing:
            raise ConfigError(f"motion clip has no joints {missing[:5]}; it has {list(self.joint_names)[:8]}...")
        return np.array([self.joint_names.index(n) for n in names])

    def validate(self, *, joint_names=None, body_names=None) -> MotionClip:
        """Check the clip (and, when given, that its names exist in the robot); returns it."""
        t = self.num_frames
        if not self.fps > 0:
            raise ConfigError(f"motion clip fps must be > 0, got {self.fps}.")
        if t < 2:
            raise ConfigError(f"motion clip needs at least 2 frames, got {t}.")
        j, b, o = len(self.joint_names), len(self.body_names), len(self.object_names)
        expected = {
            "root_pos": (t, 3),
            "root_quat": (t, 4),
            "joint_pos": (t, j),
            "joint_vel": (t, j),
            "body_pos_w": (t, b, 3),
            "body_quat_w": (t, b, 4),
            "body_lin_vel_w": (t, b, 3),
            "body_ang_vel_w": (t, b, 3),
        }
        if o:
            expected |= {"object_pos_w": (t, o, 3), "object_quat_w": (t, o, 4)}
        if self.contact_body_names or self.part_names:
            expected["contact_labels"] = (t, len(self.contact_body_names), len(self.part_names))
        unknown_objects = sorted(set(self.object_geometry) - set(self.object_names))
        if unknown_objects:
            raise ConfigError(
                f"motion clip object_geometry names {unknown_objects}, which are not among its objects "
                f"{list(self.object_names)}."
            )
        if self.contact_frame_links or self.contact_points_w.size or self.contact_points_b.size:
            c, p = len(self.contact_body_names), len(self.part_names)
            if len(self.contact_frame_links) != c:
                raise ConfigError(
                    f"motion clip contact_frame_links has {len(self.contact_frame_links)} links for "
                    f"{c} contact bodies; give one link per body with contact points."
                )
            expected |= {"contact_points_w": (t, c, p, 3), "contact_points_b": (t, c, p, 3)}
        for name, shape in expected.items():
            value = getattr(self, name)
            if tuple(value.shape) != shape:
                raise ConfigError(
                    f"motion clip {name} has shape {tuple(value.shape)}, expected {shape} "
                    f"({t} frames, {j} joints, {b} bodies, {o} objects)."
                )
            if value.dtype != bool and not np.isfinite(value).all():
                bad = int(np.argwhere(~np.isfinite(value).reshape(t, -1).all(axis=1))[0, 0])
                raise ConfigError(f"motion clip {name} has non-finite values (first at frame {bad}).")
        for name in ("root_quat", "body_quat_w", "object_quat_w"):
            value = getattr(self, name)
            if value.size:
                norms = np.linalg.norm(value, axis=-1)
                if np.abs(norms - 1).max() > UNIT_TOLERANCE:
                    raise ConfigError(
                        f"motion clip {name} has non-unit quaternions (norms {norms.min():.3f}.."
                        f"{norms.max():.3f}); quaternions must be unit and wxyz."
                    )
        for kind, have, known in (("joint", self.joint_names, joint_names), ("body", self.body_names, body_names)):
            if len(set(have)) != len(have):
                repeated = sorted(n for n in set(have) if have.count(n) > 1)
                raise ConfigError(f"motion clip {kind} names repeat: {repeated}.")
            if known is not None:
                unknown = [n for n in have if n not in set(known)]
                if unknown:
                    raise ConfigError(
                        f"motion clip {kind} names unknown to the robot: {unknown[:6]}; "
                        f"the robot has {list(known)[:6]}..."
                    )
        return self

    def save(self, path: str | Path) -> Path:
        """Write the clip atomically (temporary file, then rename)."""
        self.validate()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "schema_version": SCHEMA_VERSION,
            "quat_order": QUAT_ORDER,
            "fps": self.fps,
            "joint_names": list(self.joint_names),
            "body_names": list(self.body_names),
            "object_names": list(self.object_names),
            "contact_body_names": list(self.contact_body_names),
            "part_names": list(self.part_names),
            "contact_frame_links": list(self.contact_frame_links),
            "object_geometry": self.object_geometry,
            "source": self.source,
            "license": self.license,
        }
        with replacing(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, meta=json.dumps(meta), **{k: getattr(self, k) for k in ARRAYS})
        return path

    @classmethod
    def load(cls, path: str | Path) -> MotionClip:
        """Read a clip written by ``save`` (validated)."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"motion clip {path} does not exist (or is not a file).")
        with reading(path, "contactmimic motion clip (.npz)"):
            return cls._load(path)

    @classmethod
    def _load(cls, path: Path) -> MotionClip:
        with np.load(path, allow_pickle=False) as data:
            if "meta" not in data:
                raise ConfigError(
                    f"{path} is not a contactmimic motion clip (no meta); import it with `contactmimic motion import`."
                )
            meta = json.loads(str(data["meta"]))
            if meta.get("schema_version") != SCHEMA_VERSION or meta.get("quat_order") != QUAT_ORDER:
                raise ConfigError(
                    f"{path}: schema {meta.get('schema_version')} / {meta.get('quat_order')} is not "
                    f"{SCHEMA_VERSION} / {QUAT_ORDER}."
                )
            arrays = {k: data[k] for k in ARRAYS if k in data or k not in OPTIONAL_ARRAYS}
        names = {
            k: tuple(meta[k]) for k in ("joint_names", "body_names", "object_names", "contact_body_names", "part_names")
        }
        names["contact_frame_links"] = tuple(meta.get("contact_frame_links", ()))
        names["object_geometry"] = dict(meta.get("object_geometry", {}))
        return cls(fps=float(meta["fps"]), source=meta["source"], license=meta["license"], **names, **arrays).validate()

    def with_(self, **changes) -> MotionClip:
        return replace(self, **changes)

    def contacts_as(self, body_names: tuple[str, ...], part_names: tuple[str, ...]) -> MotionClip:
        """The clip with its contact labels (and contact points and frame links) in the order of a
        scene's ``body_names`` x ``part_names``, matched by name, never by position. A clip whose
        names are not the scene's is refused, naming both."""
        if set(self.contact_body_names) != set(body_names) or len(self.contact_body_names) != len(body_names):
            raise ConfigError(
                f"the clip's contact bodies {list(self.contact_body_names)} are not the scene's {list(body_names)}."
            )
        if set(self.part_names) != set(part_names) or len(self.part_names) != len(part_names):
            raise ConfigError(
                f"the clip's contact parts {list(self.part_names)} are not the scene's {list(part_names)}."
            )
        b = [self.contact_body_names.index(n) for n in body_names]
        p = [self.part_names.index(n) for n in part_names]
        changes = {
            "contact_body_names": tuple(body_names),
            "part_names": tuple(part_names),
            "contact_labels": self.contact_labels[:, b][:, :, p],
        }
        if self.contact_points_w.size:
            changes |= {
                "contact_points_w": self.contact_points_w[:, b][:, :, p],
                "contact_points_b": self.contact_points_b[:, b][:, :, p],
            }
        if self.contact_frame_links:
            changes["contact_frame_links"] = tuple(self.contact_frame_links[i] for i in b)
        return self.with_(**changes)


def clip_arrays_equal(a: MotionClip, b: MotionClip, atol: float = 0.0) -> bool:
    for f in fields(MotionClip):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.shape != y.shape or not np.allclose(x, y, atol=atol, rtol=0):
                return False
        elif x != y:
            return False
    return True
