"""``contactmimic dataset validate``: check a LeRobotDataset v3.0 dataset and report every problem.

Checks, in order, collecting problems instead of stopping at the first: ``info.json`` (version,
required keys, totals against the episodes), per episode its data file (readable, the episode's
rows, frame indices 0..T-1, timestamps frame_index / fps, global indices dataset_from..to), every
feature's column type against its dtype and shape, tactile values within 0-4095, each video's file
and decoded frame count against the episode length, and ``stats.json`` (every feature, count,
min <= mean <= max). Files no episode refers to are reported as notes (an interrupted write leaves
such a file; the dataset stays valid).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from contactmimic.errors import ConfigError
from contactmimic.tactile.dataset import (
    CODEBASE_VERSION,
    EPISODES_PATH,
    INFO_PATH,
    STATS_PATH,
    TACTILE_KEYS,
    TASKS_PATH,
    _arrow_type,
)
from contactmimic.tactile.layout import RAW_MAX

REQUIRED_INFO = (
    "codebase_version",
    "fps",
    "features",
    "data_path",
    "total_episodes",
    "total_frames",
    "total_tasks",
    "chunks_size",
)


def validate(root: str | Path) -> dict:
    """{"ok": bool, "problems": [...], "notes": [...]} for the dataset at ``root``."""
    from contactmimic.video import count_mp4_frames

    root = Path(root)
    if not root.is_dir():
        raise ConfigError(f"{root} is not a dataset directory (LeRobotDataset v3.0: a folder with {INFO_PATH}).")
    if not (root / INFO_PATH).is_file():
        raise ConfigError(f"{root} is not a LeRobotDataset v3.0 dataset (no {INFO_PATH}).")
    problems: list[str] = []
    notes: list[str] = []
    try:
        info = json.loads((root / INFO_PATH).read_text())
    except (OSError, json.JSONDecodeError) as err:
        return {"ok": False, "problems": [f"{INFO_PATH}: cannot be read ({err})"], "notes": []}
    missing = [k for k in REQUIRED_INFO if k not in info]
    if missing:
        return {"ok": False, "problems": [f"{INFO_PATH}: missing keys {missing}"], "notes": []}
    if info["codebase_version"] != CODEBASE_VERSION:
        problems.append(f"{INFO_PATH}: codebase_version {info['codebase_version']!r}, expected {CODEBASE_VERSION!r}")
    fps, features = info["fps"], info["features"]
    try:
        episodes = pq.read_table(root / EPISODES_PATH).to_pylist()
        tasks = pq.read_table(root / TASKS_PATH).to_pydict()
    except (OSError, pa.ArrowInvalid) as err:
        return {"ok": False, "problems": [*problems, f"episode or task metadata cannot be read: {err}"], "notes": []}
    if info["total_episodes"] != len(episodes):
        problems.append(f"{INFO_PATH}: total_episodes {info['total_episodes']} but {len(episodes)} episodes listed")
    total = sum(e["length"] for e in episodes)
    if info["total_frames"] != total:
        problems.append(f"{INFO_PATH}: total_frames {info['total_frames']} but the episodes hold {total}")
    if info["total_tasks"] != len(tasks.get("task", [])):
        problems.append(
            f"{INFO_PATH}: total_tasks {info['total_tasks']} but {TASKS_PATH} has {len(tasks.get('task', []))}"
        )
    referenced, expected_from = set(), 0
    for e in episodes:
        ep, t = e["episode_index"], e["length"]
        where = f"episode {ep}"
        if e["dataset_from_index"] != expected_from or e["dataset_to_index"] != expected_from + t:
            problems.append(
                f"{where}: dataset_from/to_index {e['dataset_from_index']}..{e['dataset_to_index']}, "
                f"expected {expected_from}..{expected_from + t}"
            )
        expected_from += t
        path = root / info["data_path"].format(chunk_index=e["data/chunk_index"], file_index=e["data/file_index"])
        referenced.add(path)
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowInvalid) as err:
            problems.append(f"{where}: data file {path.relative_to(root)} cannot be read ({err})")
            continue
        table = table.filter(pc.equal(table.column("episode_index"), ep))
        if table.num_rows != t:
            problems.append(f"{where}: {table.num_rows} frames in {path.relative_to(root)}, the episode says {t}")
            continue
        frame_index = table.column("frame_index").to_numpy()
        if not np.array_equal(frame_index, np.arange(t)):
            problems.append(f"{where}: frame_index is not 0..{t - 1}")
        stamps = table.column("timestamp").to_numpy()
        if not np.allclose(stamps, frame_index / fps, atol=1e-4):
            bad = int(np.argmax(~np.isclose(stamps, frame_index / fps, atol=1e-4)))
            problems.append(
                f"{where}: timestamp {stamps[bad]:.4f} at frame {bad}, expected {bad / fps:.4f} (fps {fps})"
            )
        if not np.array_equal(
            table.column("index").to_numpy(), np.arange(e["dataset_from_index"], e["dataset_from_index"] + t)
        ):
            problems.append(f"{where}: index column does not run dataset_from_index..dataset_to_index")
        for key, feature in features.items():
            if feature["dtype"] == "video":
                continue
            if key not in table.column_names:
                problems.append(f"{where}: feature {key} has no column in {path.relative_to(root)}")
                continue
            expected_type = _arrow_type(feature)
            if table.schema.field(key).type != expected_type:
                problems.append(
                    f"{where}: {key} is stored as {table.schema.field(key).type}, the feature says "
                    f"{feature['dtype']} {feature['shape']} ({expected_type})"
                )
                continue
            if key in TACTILE_KEYS:
                values = np.asarray(table.column(key).to_pylist())
                if values.size and values.max() > RAW_MAX:
                    problems.append(f"{where}: {key} has values up to {int(values.max())}, above the 12-bit {RAW_MAX}")
        for key, feature in features.items():
            if feature["dtype"] != "video":
                continue
            video = root / info["video_path"].format(
                video_key=key, chunk_index=e[f"videos/{key}/chunk_index"], file_index=e[f"videos/{key}/file_index"]
            )
            referenced.add(video)
            if not video.is_file():
                problems.append(f"{where}: video {video.relative_to(root)} is missing")
                continue
            try:
                frames = count_mp4_frames(video)
            except Exception as err:  # any decoder failure is a problem to report
                problems.append(f"{where}: video {video.relative_to(root)} cannot be decoded ({err})")
                continue
            if frames != t:
                problems.append(f"{where}: video {video.relative_to(root)} has {frames} frames, the episode {t}")
    problems += _check_stats(root, features, total)
    on_disk = set((root / "data").glob("*/*.parquet")) | set((root / "videos").glob("*/*/*.mp4"))
    notes += [
        f"{p.relative_to(root)} is not referenced by any episode (an interrupted write?)"
        for p in sorted(on_disk - referenced)
    ]
    return {"ok": not problems, "problems": problems, "notes": notes}


def _check_stats(root: Path, features: dict, total_frames: int) -> list[str]:
    path = root / STATS_PATH
    if not path.is_file():
        return [f"{STATS_PATH} is missing"]
    stats = json.loads(path.read_text())
    problems = []
    for key, feature in features.items():
        if key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
            continue
        s = stats.get(key)
        if s is None or not all(k in s for k in ("min", "max", "mean", "std", "count")):
            problems.append(f"{STATS_PATH}: {key} lacks min/max/mean/std/count")
            continue
        if feature["dtype"] != "video" and s["count"] != [total_frames]:
            problems.append(f"{STATS_PATH}: {key} count {s['count']} but the dataset has {total_frames} frames")
        lo, mean, hi = (np.asarray(s[k], dtype=float) for k in ("min", "mean", "max"))
        if lo.shape != hi.shape or not (np.all(lo <= mean + 1e-9) and np.all(mean <= hi + 1e-9)):
            problems.append(f"{STATS_PATH}: {key} does not satisfy min <= mean <= max")
    return problems
