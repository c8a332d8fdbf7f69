"""What PPO's mirror augmentation (``--symmetry``) costs per iteration, against the same training without it.

Two short trainings of one task in this process, one after the other (the same seed, worlds and
recipe; only ``TrainCfg.symmetry`` differs), each timed by rsl_rl's own per-iteration collection and
learning seconds (TensorBoard's ``Perf/``); the first iteration of each is dropped (its caches warm).
The augmentation doubles each minibatch and adds the mirror loss's forward pass, so it shows in the
learning time alone. Prints JSON with the two trainings' medians and their ratios.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/symmetry_cost.py --iterations 12
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
from pathlib import Path


def perf(run: Path) -> dict[str, float]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run), size_guidance={"scalars": 0})
    acc.Reload()
    out = {}
    for tag in ("Perf/collection_time", "Perf/learning_time"):
        values = [e.value for e in acc.Scalars(tag)][1:]
        out[tag.split("/")[1]] = statistics.median(values)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="motion-lean_on_backrest_1")
    parser.add_argument("--iterations", type=int, default=12)
    parser.add_argument("--num-envs", type=int, default=64)
    args = parser.parse_args()
    from contactmimic.registry import get_task
    from contactmimic.runs.train import train

    overrides = {"state_estimation": False, "stand_s": 8.0} if args.task.startswith("motion-") else None
    base = dataclasses.replace(get_task(args.task).recipe(), iterations=args.iterations, save_interval=10_000)
    result = {"task": args.task, "num_envs": args.num_envs, "iterations": args.iterations}
    with tempfile.TemporaryDirectory() as root:
        for name, symmetry in (("plain", False), ("symmetry", True)):
            run = train(
                args.task,
                dataclasses.replace(base, symmetry=symmetry),
                num_envs=args.num_envs,
                num_threads=1,
                runs_root=Path(root) / name,
                task_overrides=overrides,
            )
            result[name] = perf(run)
    for key in ("collection_time", "learning_time"):
        result[f"{key}_symmetry_over_plain"] = round(result["symmetry"][key] / result["plain"][key], 3)
    total = {k: v["collection_time"] + v["learning_time"] for k, v in result.items() if k in ("plain", "symmetry")}
    result["iteration_symmetry_over_plain"] = round(total["symmetry"] / total["plain"], 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
