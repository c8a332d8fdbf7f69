"""Did a training collapse? Per run directory, from rsl_rl's TensorBoard scalars: the iterations
logged, the value loss's largest and last values, and the policy's mean std at the start, its largest
and its last. A collapsed run shows the value loss jumping by orders of magnitude and the std running
away (the keypoint-only wipe seed that collapsed in 2026-12: value loss to 1e5, std 0.43 -> 1.56).

    .venv/bin/python scripts/training_health.py runs/contact_wipe_whiteboard/train/keypoint_s*

Prints one JSON line per run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def health(run_dir: Path) -> dict:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    tags = acc.Tags()["scalars"]
    value = [e.value for e in acc.Scalars("Loss/value")] if "Loss/value" in tags else []
    std = [e.value for e in acc.Scalars("Policy/mean_std")] if "Policy/mean_std" in tags else []
    return {"run": run_dir.name, "iterations": len(value),
            "value_loss_max": max(value, default=None), "value_loss_last": value[-1] if value else None,
            "std_first": std[0] if std else None, "std_max": max(std, default=None),
            "std_last": std[-1] if std else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    for run in parser.parse_args().runs:
        if not any(run.glob("events.out.tfevents.*")):
            raise SystemExit(f"training_health: {run} holds no TensorBoard events (a training run directory?).")
        print(json.dumps(health(run)))


if __name__ == "__main__":
    main()
