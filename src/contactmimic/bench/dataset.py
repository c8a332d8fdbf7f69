"""``contactmimic bench dataset``: frames per second of the visual-tactile generator (without and
with rendering both cameras at the dataset's 848 x 480) and of the dataset reader (tactile and
state only, and with the videos decoded), on CPU, as JSON."""

from __future__ import annotations

import datetime
import platform
import tempfile
import time
from pathlib import Path

import mujoco

from contactmimic.tactile.dataset import Dataset
from contactmimic.tactile.synth import SynthCfg, synth_dataset


def _read_rate(root: Path, videos: bool) -> float:
    ds = Dataset.open(root)
    start, frames = time.perf_counter(), 0
    for i in range(len(ds.episodes)):
        frames += len(ds.episode(i, videos=videos)["observation.tactile.left"])
    return frames / (time.perf_counter() - start)


def bench_dataset(*, seconds: float = 2.0, render_seconds: float = 1.0, width: int = 848, height: int = 480) -> dict:
    out = {
        "benchmark": "dataset",
        "episode_seconds": seconds,
        "render_episode_seconds": render_seconds,
        "resolution": [width, height],
        "mujoco_version": mujoco.__version__,
        "machine": platform.processor() or platform.machine(),
        "date": datetime.date.today().isoformat(),
    }
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        report = synth_dataset(Path(tmp) / "plain", 1, SynthCfg(seconds=seconds, render=False))
        out["generator_fps_no_render"] = report["frames"] / (time.perf_counter() - start)
        out["reader_fps_no_video"] = _read_rate(Path(tmp) / "plain", videos=False)
        try:
            start = time.perf_counter()
            report = synth_dataset(
                Path(tmp) / "video", 1, SynthCfg(seconds=render_seconds, render=True, width=width, height=height)
            )
            out["generator_fps_render"] = report["frames"] / (time.perf_counter() - start)
            out["reader_fps_with_video"] = _read_rate(Path(tmp) / "video", videos=True)
        except Exception as err:  # no GL: report it instead of a number
            out["generator_fps_render"] = None
            out["render_unavailable"] = str(err)
    return out
