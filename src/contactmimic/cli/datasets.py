"""CLI commands about visual-tactile datasets: dataset synth (the simulated generator, with its
real config ``tactile.synth.SynthCfg`` as flags), validate and view."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import tyro

from contactmimic.tactile.synth import SynthCfg


@dataclass(frozen=True)
class DatasetSynth:
    """Simulate a visual-tactile dataset: towel and sponge, strong and weak pressure, N episodes each."""

    out: str
    episodes: int = 2
    """Episodes per task (4 tasks: Towel/Sponge x Strong/Weak)."""
    synth: tyro.conf.OmitArgPrefixes[SynthCfg] = field(default_factory=lambda: SynthCfg(seconds=4.0))
    seed: int = 0


def run_dataset_synth(cmd: DatasetSynth, ctx) -> int:
    from contactmimic.tactile.synth import synth_dataset

    print(json.dumps(synth_dataset(cmd.out, cmd.episodes, cmd.synth, seed=cmd.seed)))
    return 0


@dataclass(frozen=True)
class DatasetValidate:
    """Check a LeRobotDataset v3.0 visual-tactile dataset; prints every problem found (exit 1 if any)."""

    path: tyro.conf.Positional[str]


def run_dataset_validate(cmd: DatasetValidate, ctx) -> int:
    from contactmimic.tactile.validate import validate

    report = validate(cmd.path)
    print(json.dumps(report, indent=1))
    return 0 if report["ok"] else 1


@dataclass(frozen=True)
class DatasetView:
    """Render an episode (cameras and tactile heatmaps) to mp4, and the dataset's per-task tactile summary."""

    path: tyro.conf.Positional[str]
    episode: int = 0
    out: str = "episode.mp4"
    summary: str | None = None
    """Also write the per-task tactile-intensity plot (PNG) here."""


def run_dataset_view(cmd: DatasetView, ctx) -> int:
    from contactmimic.tactile.dataset import Dataset
    from contactmimic.tactile.viz import episode_video, summary_plot

    ds = Dataset.open(cmd.path)
    result = {"video": str(episode_video(ds, cmd.episode, cmd.out))}
    if cmd.summary:
        result["summary"] = {"plot": cmd.summary, "intensity_by_task": summary_plot(ds, cmd.summary)}
    print(json.dumps(result))
    return 0
