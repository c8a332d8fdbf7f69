"""What PPO's mirror augmentation (``--symmetry``) costs per iteration, against the same training without it.

Two short trainings of one task in this process, one after the other (the same seed, worlds and
recipe; only ``TrainCfg.symmetry`` differs), each timed by rsl_rl's own per-iteration collection and
learning seconds (TensorBoard's ``Perf/``); the first iteration of each is dropped (its caches warm).
The augmentation doubles each minibatch and adds the mirror loss's forward pass, so it shows in the
learning time alone. Prints JSON with the two trainings' medians and their ratios.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/symmetry_cost.py --iterations 12

``--mirror-pass`` compares instead the two ways of computing the mirror loss, both with the augmentation and
``--mirror-loss`` (default 10, the ten-motion recipe's): rsl_rl's own second actor pass against
``rl.symmetry.SharedPassSymmetry`` (the mean of PPO's pass), in alternating rounds (``--rounds``):

    OMP_NUM_THREADS=1 .venv/bin/python scripts/symmetry_cost.py --mirror-pass --num-envs 256 --iterations 6 --rounds 2

``--learning-epochs A B`` compares PPO's passes over each rollout the same way (both with the augmentation, the
mirror loss and the shared pass): the tracking recipe's fifteenth round's budget,

    OMP_NUM_THREADS=1 .venv/bin/python scripts/symmetry_cost.py --learning-epochs 5 3 --task motion-sit_and_squat \
        --num-envs 256 --iterations 6 --rounds 2
"""

from __future__ import annotations

import argparse
import contextlib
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


def alternating(args, overrides, variants: dict) -> tuple[dict, dict, dict]:
    """Rounds of the same short training under each variant (name: (TrainCfg, a context manager factory)), their
    order reversed every other round; each round's Perf medians, their medians over rounds, and the iteration's."""
    from contactmimic.runs.train import train

    names = list(variants)
    rounds: dict[str, list[dict]] = {n: [] for n in names}
    with tempfile.TemporaryDirectory() as root:
        for k in range(args.rounds):
            for name in names if k % 2 == 0 else names[::-1]:
                cfg, context = variants[name]
                with context():
                    run = train(
                        args.task,
                        cfg,
                        num_envs=args.num_envs,
                        num_threads=1,
                        runs_root=Path(root) / f"{name}{k}",
                        task_overrides=overrides,
                    )
                rounds[name].append(perf(run))
    med = {n: {m: statistics.median(r[m] for r in v) for m in v[0]} for n, v in rounds.items()}
    total = {n: v["collection_time"] + v["learning_time"] for n, v in med.items()}
    return rounds, med, total


def mirror_pass(args, base, overrides) -> dict:
    """Alternating rounds of the same short training with rsl_rl's mirror-loss pass and with the shared one."""
    from unittest import mock

    cfg = dataclasses.replace(base, symmetry=True, mirror_loss=args.mirror_loss)
    rounds, med, total = alternating(
        args,
        overrides,
        {
            "rsl_rl_pass": (cfg, lambda: mock.patch("contactmimic.rl.runner.share_the_actor_pass", lambda alg: None)),
            "shared_pass": (cfg, contextlib.nullcontext),
        },
    )
    return {
        "mirror_loss": args.mirror_loss,
        "rounds": rounds,
        "medians": med,
        "learning_shared_over_rsl_rl": round(
            med["shared_pass"]["learning_time"] / med["rsl_rl_pass"]["learning_time"], 3
        ),
        "iteration_shared_over_rsl_rl": round(total["shared_pass"] / total["rsl_rl_pass"], 3),
    }


def epochs_ab(args, base, overrides) -> dict:
    """Alternating rounds of the same short training with ``A`` and with ``B`` PPO epochs per rollout."""
    a, b = args.learning_epochs
    cfg = dataclasses.replace(base, symmetry=True, mirror_loss=args.mirror_loss)
    rounds, med, total = alternating(
        args,
        overrides,
        {f"epochs_{e}": (dataclasses.replace(cfg, num_learning_epochs=e), contextlib.nullcontext) for e in (a, b)},
    )
    return {
        "rounds": rounds,
        "medians": med,
        f"iteration_{b}_over_{a}": round(total[f"epochs_{b}"] / total[f"epochs_{a}"], 3),
        "iterations_at_equal_wall_for_750": round(750 * total[f"epochs_{a}"] / total[f"epochs_{b}"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="motion-lean_on_backrest_1")
    parser.add_argument("--iterations", type=int, default=12)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--mirror-pass", action="store_true", help="rsl_rl's second actor pass against the shared one")
    parser.add_argument("--mirror-loss", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--learning-epochs", type=int, nargs=2, metavar=("A", "B"), help="PPO epochs A against B")
    args = parser.parse_args()
    from contactmimic.registry import get_task
    from contactmimic.runs.train import train

    overrides = {"state_estimation": False, "stand_s": 8.0} if args.task.startswith("motion-") else None
    base = dataclasses.replace(get_task(args.task).recipe(), iterations=args.iterations, save_interval=10_000)
    result = {"task": args.task, "num_envs": args.num_envs, "iterations": args.iterations}
    if args.mirror_pass:
        print(json.dumps(result | mirror_pass(args, base, overrides)))
        return
    if args.learning_epochs:
        print(json.dumps(result | epochs_ab(args, base, overrides)))
        return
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
