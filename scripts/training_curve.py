"""A G1 training's own curve from its TensorBoard log: mean episode length and mean reward against env
steps and against the run's training seconds (collection plus update), one line per run.

The ten-motion study shows this curve beside each motion's figures (docs/results/contactmimic_ten/):
it says whether a training was still improving at its budget, which the final evaluation alone cannot.

    .venv/bin/python scripts/training_curve.py runs/contact_sit_and_squat/train/contactmimic_s0 \
        --out docs/results/contact_sit_and_squat/training_curve.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tracking_curves import training_seconds

TAGS = ("Train/mean_episode_length", "Train/mean_reward")


def scalars(run_dir: Path, tag: str) -> list[tuple[int, float]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    rows: dict[int, float] = {}
    for events in sorted(run_dir.glob("events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        if tag in acc.Tags()["scalars"]:
            rows |= {e.step: e.value for e in acc.Scalars(tag)}
    return sorted(rows.items())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--smooth", type=int, default=25, help="iterations per moving-average window")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from contactmimic.atomic import replacing

    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for run in args.runs:
        config = json.loads((run / "config.json").read_text())
        steps_per_it = config["num_envs"] * config["train_cfg"]["num_steps_per_env"]
        seconds = training_seconds(run)
        for row, tag in enumerate(TAGS):
            its, values = map(np.asarray, zip(*scalars(run, tag), strict=True))
            kernel = np.ones(args.smooth) / args.smooth
            smooth = np.convolve(values, kernel, mode="valid")
            x_its = its[args.smooth - 1:]
            label = f"{config['task']} s{config['train_cfg']['seed']}"
            axes[row, 0].plot((x_its + 1) * steps_per_it / 1e6, smooth, label=label)
            if seconds:
                wall = np.asarray(seconds)[np.minimum(x_its, len(seconds) - 1)]
                axes[row, 1].plot(wall / 60, smooth, label=label)
            axes[row, 0].set_ylabel(tag.split("/")[1].replace("_", " ") + f" ({args.smooth}-it mean)")
    axes[1, 0].set_xlabel("env steps (M)")
    axes[1, 1].set_xlabel("training minutes (collection + update)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    with replacing(args.out) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    print(json.dumps({"out": str(args.out)}))


if __name__ == "__main__":
    main()
