"""The taxel layout of a tactile hand: sensor regions as a table, the sparse 21-value view, and
normalization of raw readings.

The default is the vendor layout of the CONTACTMIMIC dataset's hands (1,062 taxels per hand):
four fingers (index, middle, ring, little) with a tip (3 x 3), nail (12 x 8) and pad (10 x 8); the
thumb with a tip (3 x 3), nail (12 x 8), middle pad (3 x 3) and pad (12 x 8); the palm (8 x 14).
Taxel indices run region after region in that order (index finger first, palm last), row-major
inside a region. Another layout can be loaded from a JSON file (``TaxelLayout.load``) with the same
fields.

Each taxel has a position on a nominal hand model (hand frame, metres: x across the palm toward
the little finger, y along the fingers, z out of the palm), from each region's grid centred at its
nominal place with a 2.5 mm pitch (1.5 mm for 3 x 3 tips): enough to draw and simulate the layout;
a real hand's calibration would replace it through the JSON file.

Sparse view (21 values per hand, 42 for both, a 98 % reduction): one pooled value per finger
region (4 fingers x tip, nail, pad = 12; thumb tip, nail, middle, pad = 4) and the palm pooled in
5 zones (bands of its 14 columns: 3, 3, 2, 3, 3 wide). Pooling is the mean (``pool="max"`` too).

Raw readings are 12-bit (0-4095) and stored as uint16; ``normalize`` gives x / 4095 in [0, 1].
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from contactmimic.atomic import write_json
from contactmimic.errors import ConfigError, check

RAW_MAX = 4095
FINGERS = ("index", "middle", "ring", "little")
PALM_ZONE_COLUMNS = ((0, 3), (3, 6), (6, 8), (8, 11), (11, 14))


@dataclass(frozen=True)
class Region:
    """One grid of taxels: ``rows`` x ``cols`` taxels with indices [start, start + rows * cols)."""

    finger: str
    """index, middle, ring, little, thumb, or palm."""
    part: str
    """tip, nail, pad, middle (thumb only) or palm."""
    rows: int
    cols: int
    start: int
    center: tuple[float, float, float]
    """Nominal centre of the grid on the hand model (hand frame, m)."""
    pitch: float
    """Distance between neighbouring taxels (m)."""

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def stop(self) -> int:
        return self.start + self.size

    @property
    def name(self) -> str:
        return self.finger if self.finger == self.part else f"{self.finger}_{self.part}"

    def positions(self) -> np.ndarray:
        """(rows * cols, 3) taxel positions, row-major: rows along y (toward the fingertip), columns along x."""
        r, c = np.meshgrid(
            np.arange(self.rows) - (self.rows - 1) / 2, np.arange(self.cols) - (self.cols - 1) / 2, indexing="ij"
        )
        grid = np.stack([c.ravel() * self.pitch, r.ravel() * self.pitch, np.zeros(self.size)], axis=1)
        return grid + np.asarray(self.center)


def _vendor_regions() -> list[tuple[str, str, int, int, tuple[float, float, float], float]]:
    out = []
    for i, finger in enumerate(FINGERS):  # fingers 20 mm apart across the palm, segments along y
        x = -0.03 + 0.02 * i
        out += [
            (finger, "tip", 3, 3, (x, 0.175, 0.0), 0.0015),
            (finger, "nail", 12, 8, (x, 0.150, 0.0), 0.0025),
            (finger, "pad", 10, 8, (x, 0.115, 0.0), 0.0025),
        ]
    out += [
        ("thumb", "tip", 3, 3, (-0.065, 0.125, 0.0), 0.0015),
        ("thumb", "nail", 12, 8, (-0.065, 0.100, 0.0), 0.0025),
        ("thumb", "middle", 3, 3, (-0.060, 0.075, 0.0), 0.0015),
        ("thumb", "pad", 12, 8, (-0.055, 0.050, 0.0), 0.0025),
        ("palm", "palm", 8, 14, (0.0, 0.045, 0.0), 0.005),
    ]
    return out


@dataclass(frozen=True)
class TaxelLayout:
    """The regions of one hand (both hands share the layout; the left hand is the mirror image)."""

    regions: tuple[Region, ...]

    def __post_init__(self) -> None:
        check(len(self.regions) > 0, "TaxelLayout needs at least one region.")
        at = 0
        for region in self.regions:
            check(region.rows > 0 and region.cols > 0, f"region {region.name}: rows and cols must be > 0.")
            check(
                region.start == at,
                f"region {region.name} starts at {region.start}, expected {at}: regions must "
                "cover the indices in order without gaps or overlaps.",
            )
            at = region.stop
        names = [r.name for r in self.regions]
        check(len(set(names)) == len(names), f"TaxelLayout region names repeat: {names}.")

    @classmethod
    def vendor(cls) -> TaxelLayout:
        regions, at = [], 0
        for finger, part, rows, cols, center, pitch in _vendor_regions():
            regions.append(Region(finger, part, rows, cols, at, center, pitch))
            at += rows * cols
        return cls(tuple(regions))

    @property
    def num_taxels(self) -> int:
        return self.regions[-1].stop

    def region(self, name: str) -> Region:
        for r in self.regions:
            if r.name == name:
                return r
        raise ConfigError(f"no taxel region {name!r}; regions: {[r.name for r in self.regions]}.")

    def table(self) -> list[dict]:
        """One row per region: name, grid shape, index range (what docs and viewers show)."""
        return [
            {
                "region": r.name,
                "finger": r.finger,
                "part": r.part,
                "grid": [r.rows, r.cols],
                "start": r.start,
                "stop": r.stop,
                "taxels": r.size,
            }
            for r in self.regions
        ]

    def positions(self, hand: str = "right") -> np.ndarray:
        """(num_taxels, 3) every taxel's position on the nominal hand model; the left hand mirrors x."""
        check(hand in ("left", "right"), f"hand must be 'left' or 'right', got {hand!r}.")
        pos = np.concatenate([r.positions() for r in self.regions])
        if hand == "left":
            pos[:, 0] *= -1
        return pos

    # -- the sparse view ---------------------------------------------------------------------------

    def sparse_groups(self) -> list[tuple[str, np.ndarray]]:
        """(name, taxel indices) of each sparse value: one per non-palm region, 5 palm zones."""
        groups = []
        for r in self.regions:
            if r.part == "palm":
                grid = np.arange(r.start, r.stop).reshape(r.rows, r.cols)
                for z, (a, b) in enumerate(PALM_ZONE_COLUMNS):
                    check(b <= r.cols, f"palm zones need {PALM_ZONE_COLUMNS[-1][1]} columns, the palm has {r.cols}.")
                    groups.append((f"palm_zone{z}", grid[:, a:b].ravel()))
            else:
                groups.append((r.name, np.arange(r.start, r.stop)))
        return groups

    def sparse(self, frames: np.ndarray, pool: str = "mean") -> np.ndarray:
        """(..., num_sparse) pooled values of (..., num_taxels) readings (raw or normalized)."""
        frames = np.asarray(frames)
        check(
            frames.shape[-1] == self.num_taxels,
            f"sparse: readings must end in {self.num_taxels} taxels, got shape {frames.shape}.",
        )
        reduce = {"mean": np.mean, "max": np.max}.get(pool)
        if reduce is None:
            raise ConfigError(f"sparse: pool must be 'mean' or 'max', got {pool!r}.")
        return np.stack(
            [reduce(frames[..., idx].astype(np.float64), axis=-1) for _, idx in self.sparse_groups()], axis=-1
        )

    # -- files -------------------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        return write_json({"regions": [asdict(r) for r in self.regions]}, path)

    @classmethod
    def load(cls, path: str | Path) -> TaxelLayout:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"taxel layout {path} does not exist.")
        try:
            rows = json.loads(path.read_text())["regions"]
            return cls(tuple(Region(**(r | {"center": tuple(r["center"])})) for r in rows))
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            raise ConfigError(
                f"taxel layout {path}: expected {{'regions': [{{finger, part, rows, cols, start, "
                f"center, pitch}}, ...]}} ({err})."
            ) from err


def normalize(raw: np.ndarray) -> np.ndarray:
    """x_raw / 4095 as float32 in [0, 1]; raw values outside 0-4095 are an error, not clipped."""
    raw = np.asarray(raw)
    if raw.size and (raw.min() < 0 or raw.max() > RAW_MAX):
        raise ConfigError(f"tactile readings must be 12-bit raw values in 0-{RAW_MAX}; got {raw.min()}..{raw.max()}.")
    return (raw.astype(np.float32) / RAW_MAX).astype(np.float32)
