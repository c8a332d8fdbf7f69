"""Did a training collapse? Per run directory, from rsl_rl's TensorBoard scalars: the iterations
logged, the value loss's largest value (and where), how many iterations it spent above 100, its last
value, and the policy's mean std at the start, its largest and its last; the action-rate term's
worst episode value (the wipe's blowups came with it 1000x its usual size:
docs/results/tracking_recipe/, fifth round). A collapsed run shows the value loss jumping by orders
of magnitude and the std running away (the keypoint-only wipe seed that collapsed in 2026-12:
value loss to 1e5, std 0.43 -> 1.56).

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
    steps = [e.step for e in acc.Scalars("Loss/value")] if value else []
    rate = "Episode_Reward/action_rate"
    action_rate = [e.value for e in acc.Scalars(rate)] if rate in tags else []
    return {"run": run_dir.name, "iterations": len(value),
            "value_loss_max": max(value, default=None),
            "value_loss_max_at": steps[value.index(max(value))] if value else None,
            "value_loss_over_100": sum(v > 100 for v in value), "value_loss_last": value[-1] if value else None,
            "action_rate_min": min(action_rate, default=None),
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
