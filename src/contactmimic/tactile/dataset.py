"""Visual-tactile-action datasets in the LeRobotDataset v3.0 layout, written and read with pyarrow and PyAV.

Why written here: lerobot 0.6 needs Python 3.12 and cannot be installed on our machines, so the
layout of its v3.0 format is reproduced from its published description (``tests/test_tactile_dataset.py``
checks every part of it):

    meta/info.json                                   codebase_version "v3.0", fps, features, path templates
    meta/stats.json                                  per feature: min, max, mean, std, count
    meta/tasks.parquet                               task string (the pandas index) -> task_index
    meta/episodes/chunk-000/file-000.parquet         one row per episode: length, tasks, data and video
                                                     file indices, dataset_from/to_index, timestamps
    data/chunk-XXX/file-XXX.parquet                  frames: features + timestamp, frame_index,
                                                     episode_index, index, task_index
    videos/<key>/chunk-XXX/file-XXX.mp4              H.264, one stream per camera feature

Each episode goes to its own data file and video files (a valid v3.0 layout: a file may hold one
episode or many). Writing is append-only and atomic per episode: the episode's data and videos are
written to temporary files and renamed, and only then are the metadata files (episodes, tasks,
stats, info) rewritten, each atomically. A crash mid-episode therefore leaves the dataset as it was
before the episode (at most an unreferenced file, which the next episode overwrites and
``validate`` reports as a note).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from contactmimic.atomic import replacing, write_json
from contactmimic.errors import ConfigError, check, reading
from contactmimic.tactile.layout import RAW_MAX

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000
INFO_PATH, STATS_PATH, TASKS_PATH = "meta/info.json", "meta/stats.json", "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
INDEX_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
TACTILE_KEYS = ("observation.tactile.left", "observation.tactile.right", "observation.tactile_carpet")
_ARROW = {
    "float32": pa.float32(),
    "float64": pa.float64(),
    "int64": pa.int64(),
    "int32": pa.int32(),
    "uint16": pa.uint16(),
    "uint8": pa.uint8(),
    "bool": pa.bool_(),
}


def tactile_features(
    *,
    state_names: list[str],
    action_names: list[str],
    image_shape: tuple[int, int] = (480, 848),
    carpet_shape: tuple[int, int] = (32, 32),
    taxels: int = 1062,
    fps: int = 30,
) -> dict:
    """The features of the CONTACTMIMIC visual-tactile-action dataset (LeRobot feature dicts)."""
    h, w = image_shape

    def video() -> dict:
        return {
            "dtype": "video",
            "shape": [h, w, 3],
            "names": ["height", "width", "channels"],
            "info": {
                "video.height": h,
                "video.width": w,
                "video.codec": "h264",
                "video.pix_fmt": "yuv420p",
                "video.is_depth_map": False,
                "video.fps": fps,
                "video.channels": 3,
                "has_audio": False,
            },
        }

    return {
        "observation.images.egocentric": video(),
        "observation.images.third_person": video(),
        "observation.tactile.left": {"dtype": "uint16", "shape": [taxels], "names": None},
        "observation.tactile.right": {"dtype": "uint16", "shape": [taxels], "names": None},
        "observation.tactile_carpet": {"dtype": "uint16", "shape": list(carpet_shape), "names": ["rows", "cols"]},
        "observation.state": {"dtype": "float32", "shape": [len(state_names)], "names": list(state_names)},
        "action": {"dtype": "float32", "shape": [len(action_names)], "names": list(action_names)},
        "pressure": {"dtype": "int64", "shape": [1], "names": ["weak_0_strong_1"]},
    }


def _arrow_type(feature: dict) -> pa.DataType:
    base = _ARROW[feature["dtype"]]
    shape = list(feature["shape"])
    if shape == [1]:
        return base
    for n in reversed(shape):
        base = pa.list_(base, n)
    return base


def _atomic_write(path: Path, write) -> None:
    """``write(tmp_path)`` then rename onto ``path``."""
    with replacing(path) as tmp:
        write(tmp)


def _write_json(path: Path, data: dict) -> None:
    write_json(data, path, indent=4)


def _stats(values: np.ndarray) -> dict:
    """min, max, mean, std over frames (axis 0), per element; count = frames."""
    v = values.astype(np.float64)
    return {
        "min": v.min(axis=0).tolist(),
        "max": v.max(axis=0).tolist(),
        "mean": v.mean(axis=0).tolist(),
        "std": v.std(axis=0).tolist(),
        "count": [len(v)],
    }


def _image_stats(frames: np.ndarray) -> dict:
    """Per-channel stats of [0, 1] images, shaped (3, 1, 1) as lerobot stores them (every 4th frame)."""
    v = frames[::4].astype(np.float64) / 255.0  # (T, H, W, 3)
    per = lambda f: [[[float(x)]] for x in f(v, axis=(0, 1, 2))]  # noqa: E731
    return {"min": per(np.min), "max": per(np.max), "mean": per(np.mean), "std": per(np.std), "count": [len(v)]}


def _merge_stats(a: dict, b: dict) -> dict:
    """Stats of the union of two frame sets from their stats (exact for mean and std)."""
    na, nb = a["count"][0], b["count"][0]
    ma, mb, sa, sb = (np.asarray(x, dtype=np.float64) for x in (a["mean"], b["mean"], a["std"], b["std"]))
    n = na + nb
    mean = (na * ma + nb * mb) / n
    var = (na * (sa**2 + (ma - mean) ** 2) + nb * (sb**2 + (mb - mean) ** 2)) / n
    return {
        "min": np.minimum(a["min"], b["min"]).tolist(),
        "max": np.maximum(a["max"], b["max"]).tolist(),
        "mean": mean.tolist(),
        "std": np.sqrt(var).tolist(),
        "count": [int(n)],
    }


@dataclass
class DatasetWriter:
    """Appends episodes to a dataset at ``root`` (created with ``features`` and ``fps`` if new)."""

    root: Path
    features: dict
    fps: int
    robot_type: str | None = None
    _info: dict = field(init=False)

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        for key in self.features:
            check("/" not in key, f"feature names may not contain '/': {key!r}.")
        if (self.root / INFO_PATH).is_file():
            self._info = json.loads((self.root / INFO_PATH).read_text())
            existing = {k: v for k, v in self._info["features"].items() if k not in INDEX_FEATURES}
            if existing != self.features or self._info["fps"] != self.fps:
                raise ConfigError(
                    f"dataset {self.root} exists with other features or fps; append with the same "
                    "ones or write a new dataset."
                )
        else:
            self._info = {
                "codebase_version": CODEBASE_VERSION,
                "robot_type": self.robot_type,
                "total_episodes": 0,
                "total_frames": 0,
                "total_tasks": 0,
                "chunks_size": CHUNKS_SIZE,
                "data_files_size_in_mb": 100,
                "video_files_size_in_mb": 200,
                "fps": self.fps,
                "splits": {},
                "data_path": DATA_PATH,
                "video_path": VIDEO_PATH if self.video_keys else None,
                "features": self.features | INDEX_FEATURES,
            }

    @property
    def video_keys(self) -> list[str]:
        return [k for k, f in self.features.items() if f["dtype"] == "video"]

    @property
    def num_episodes(self) -> int:
        """Episodes the dataset holds (complete ones: each is written atomically)."""
        return int(self._info["total_episodes"])

    def episode_task(self, index: int) -> str:
        """The task of episode ``index``."""
        return self._episodes()[index]["tasks"][0]

    def _tasks(self) -> list[str]:
        path = self.root / TASKS_PATH
        if not path.is_file():
            return []
        table = pq.read_table(path)
        order = np.argsort(table.column("task_index").to_numpy())
        return [table.column("task").to_pylist()[i] for i in order]

    def _episodes(self) -> list[dict]:
        path = self.root / EPISODES_PATH
        return pq.read_table(path).to_pylist() if path.is_file() else []

    def add_episode(self, frames: Mapping[str, np.ndarray], task: str) -> int:
        """Append one episode: ``frames[key]`` is (T, *shape) for every feature (videos (T, H, W, 3)
        uint8). Returns its episode index. Nothing is visible until the episode is complete."""
        from contactmimic.video import write_mp4

        missing = sorted(set(self.features) - set(frames))
        check(not missing, f"add_episode: frames lack features {missing}.")
        lengths = {k: len(frames[k]) for k in self.features}
        t = lengths[next(iter(lengths))]
        check(
            t > 0 and len(set(lengths.values())) == 1,
            f"add_episode: every feature needs the same T > 0 frames, got {lengths}.",
        )
        for key, feature in self.features.items():
            value = np.asarray(frames[key])
            if feature["dtype"] == "video":
                check(
                    value.dtype == np.uint8 and list(value.shape[1:]) == list(feature["shape"]),
                    f"add_episode: {key} must be (T, {', '.join(map(str, feature['shape']))}) uint8, got "
                    f"{value.shape} {value.dtype}.",
                )
            else:
                shape, expected = list(value.shape[1:]), list(feature["shape"])
                check(
                    shape == expected or (expected == [1] and shape == []),
                    f"add_episode: {key} frames have shape {value.shape[1:]}, the feature says {feature['shape']}.",
                )
            if key in TACTILE_KEYS:
                check(
                    value.min() >= 0 and value.max() <= RAW_MAX,
                    f"add_episode: {key} has values {value.min()}..{value.max()}; raw taxels are 0-{RAW_MAX}.",
                )
        episodes, tasks = self._episodes(), self._tasks()
        episode = len(episodes)
        if task not in tasks:
            tasks.append(task)
        task_index = tasks.index(task)
        start = self._info["total_frames"]
        chunk, file = divmod(episode, CHUNKS_SIZE)
        # 1. the episode's own files (atomic each)
        columns = {}
        for key, feature in self.features.items():
            if feature["dtype"] == "video":
                continue
            value = np.asarray(frames[key]).astype(feature["dtype"])
            if list(feature["shape"]) == [1]:
                value = value.reshape(t)
            columns[key] = pa.array(value.tolist(), type=_arrow_type(feature))
        columns |= {
            "timestamp": pa.array(np.arange(t, dtype=np.float32) / self.fps, pa.float32()),
            "frame_index": pa.array(np.arange(t), pa.int64()),
            "episode_index": pa.array(np.full(t, episode), pa.int64()),
            "index": pa.array(np.arange(start, start + t), pa.int64()),
            "task_index": pa.array(np.full(t, task_index), pa.int64()),
        }
        data_path = self.root / DATA_PATH.format(chunk_index=chunk, file_index=file)
        _atomic_write(data_path, lambda tmp: pq.write_table(pa.table(columns), tmp))
        row = {
            "episode_index": episode,
            "tasks": [task],
            "length": t,
            "data/chunk_index": chunk,
            "data/file_index": file,
            "dataset_from_index": start,
            "dataset_to_index": start + t,
        }
        for key in self.video_keys:
            write_mp4(
                list(frames[key]),
                self.root / VIDEO_PATH.format(video_key=key, chunk_index=chunk, file_index=file),
                self.fps,
            )
            row |= {
                f"videos/{key}/chunk_index": chunk,
                f"videos/{key}/file_index": file,
                f"videos/{key}/from_timestamp": 0.0,
                f"videos/{key}/to_timestamp": t / self.fps,
            }
        row |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0}
        # 2. the metadata, each file atomically, episodes last but one and info last
        stats_path = self.root / STATS_PATH
        old = json.loads(stats_path.read_text()) if stats_path.is_file() else {}
        stats = {}
        for key, feature in self.features.items():
            new = (
                _image_stats(np.asarray(frames[key]))
                if feature["dtype"] == "video"
                else _stats(
                    np.asarray(frames[key]).reshape(t, -1) if list(feature["shape"]) == [1] else np.asarray(frames[key])
                )
            )
            stats[key] = _merge_stats(old[key], new) if key in old else new
        _write_json(stats_path, stats)
        task_table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks)})
        task_table = task_table.replace_schema_metadata(
            {
                "pandas": json.dumps(
                    {
                        "index_columns": ["task"],
                        "column_indexes": [],
                        "columns": [
                            {
                                "name": "task_index",
                                "field_name": "task_index",
                                "pandas_type": "int64",
                                "numpy_type": "int64",
                                "metadata": None,
                            },
                            {
                                "name": "task",
                                "field_name": "task",
                                "pandas_type": "unicode",
                                "numpy_type": "object",
                                "metadata": None,
                            },
                        ],
                        "pandas_version": "2.2.0",
                    }
                )
            }
        )
        _atomic_write(self.root / TASKS_PATH, lambda tmp: pq.write_table(task_table, tmp))
        _atomic_write(
            self.root / EPISODES_PATH, lambda tmp: pq.write_table(pa.Table.from_pylist([*episodes, row]), tmp)
        )
        self._info |= {
            "total_episodes": episode + 1,
            "total_frames": start + t,
            "total_tasks": len(tasks),
            "splits": {"train": f"0:{episode + 1}"},
        }
        _write_json(self.root / INFO_PATH, self._info)
        return episode


@dataclass(frozen=True)
class Dataset:
    """A dataset read back: ``info``, ``stats``, ``tasks`` (by index), ``episodes`` (rows)."""

    root: Path
    info: dict
    stats: dict
    tasks: list[str]
    episodes: list[dict]

    @classmethod
    def open(cls, root: str | Path) -> Dataset:
        root = Path(root)
        if not (root / INFO_PATH).is_file():
            raise ConfigError(f"{root} is not a LeRobotDataset v3.0 dataset (no {INFO_PATH}).")
        with reading(root, "LeRobotDataset v3.0 dataset"):
            return cls._open(root)

    @classmethod
    def _open(cls, root: Path) -> Dataset:
        info = json.loads((root / INFO_PATH).read_text())
        if not isinstance(info, dict):
            raise ConfigError(f"{root / INFO_PATH} is not a JSON object.")
        if info.get("codebase_version") != CODEBASE_VERSION:
            raise ConfigError(
                f"{root}: codebase_version {info.get('codebase_version')!r}, expected {CODEBASE_VERSION}."
            )
        stats = json.loads((root / STATS_PATH).read_text()) if (root / STATS_PATH).is_file() else {}
        tasks = pq.read_table(root / TASKS_PATH).to_pydict() if (root / TASKS_PATH).is_file() else {"task": []}
        order = np.argsort(tasks.get("task_index", []))
        episodes = pq.read_table(root / EPISODES_PATH).to_pylist() if (root / EPISODES_PATH).is_file() else []
        return cls(root, info, stats, [tasks["task"][i] for i in order], episodes)

    def episode(self, index: int, *, videos: bool = True) -> dict[str, np.ndarray]:
        """Every feature of one episode as arrays (T, *shape); videos decoded when ``videos``."""
        from contactmimic.video import read_mp4

        check(0 <= index < len(self.episodes), f"episode {index} out of range [0, {len(self.episodes)}).")
        row = self.episodes[index]
        path = self.root / self.info["data_path"].format(
            chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
        )
        table = pq.read_table(path)
        table = table.filter(pc.equal(table.column("episode_index"), index))
        out = {}
        for key, feature in self.info["features"].items():
            if feature["dtype"] == "video":
                if videos:
                    out[key] = read_mp4(
                        self.root
                        / self.info["video_path"].format(
                            video_key=key,
                            chunk_index=row[f"videos/{key}/chunk_index"],
                            file_index=row[f"videos/{key}/file_index"],
                        )
                    )
                continue
            column = table.column(key)
            out[key] = np.asarray(column.to_pylist(), dtype=feature["dtype"])
        return out
