"""Choose a G1 training's shipped checkpoint by the ten-motion study's rule and ship it
(docs/results/contactmimic_ten/README.md).

Each candidate (the 2000th, 2500th and 3000th checkpoints by default) runs the contact protocol on
the original clip, command on and off, 16 episodes each, from both starts (``kicked``: training's
start noise, the protocol's default; ``still``: mjlab's play mode). The rule: the fewest kicked-start
terminations (mean of on and off), ties within ``--tie`` broken by the lower still-start root-relative
MPJPE. An evaluation already on disk (``RUN_DIR/eval/curve_model_N[_still].json``, the files
``scripts/tracking_curves.py`` writes) is not redone. ``--ship NAME`` then exports the chosen one with
``scripts/ship_policy.py`` and writes ``--out`` (default docs/results/contactmimic_ten/NAME.json).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/choose_checkpoint.py runs/contact_sit_and_squat/train/contactmimic_s0 \
        --ship sit_and_squat
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from contactmimic.atomic import write_json
from contactmimic.eval.contact_eval import evaluate_contact, save_results

STARTS = ("kicked", "still")
METRICS = ("contact_steps_motion", "contact_steps_other", "mpjpe_root_mm", "mpjpe_global_mm", "terminated")
PROTOCOL = ("eval-contact, 16 episodes per condition from the first frame, clean observations, original "
            "keypoints (docs/evaluation.md); kicked: training's start noise, still: mjlab's play mode")


def evaluation(run_dir: Path, iteration: int, start: str, episodes: int) -> list[dict]:
    """The protocol's rows for ``model_<iteration>.pt`` from ``start``, cached under ``run_dir/eval``."""
    ckpt = run_dir / f"model_{iteration}.pt"
    if not ckpt.is_file():
        raise SystemExit(f"choose_checkpoint: {ckpt} does not exist; the run's checkpoints: "
                         f"{sorted(p.name for p in run_dir.glob('model_*.pt'))[-3:]} ...")
    path = run_dir / "eval" / (f"curve_{ckpt.stem}.json" if start == "kicked" else f"curve_{ckpt.stem}_{start}.json")
    if not path.is_file():
        save_results(evaluate_contact({"candidate": [str(ckpt)]}, episodes=episodes, num_threads=1, start=start,
                                      conditions=("original-on", "original-off")), path)
    return json.loads(path.read_text())["results"]


def means(rows: list[dict]) -> dict[str, dict[str, float]]:
    return {r["condition"]: {m: round(r["metrics"][m]["mean"], 3) for m in METRICS if r["metrics"].get(m) is not None}
            for r in rows}


def choose(figures: dict[int, dict[str, dict]], tie: float) -> int:
    """The rule: fewest kicked-start terminations (mean over conditions), ties within ``tie`` broken by the
    lower still-start root-relative MPJPE (mean over conditions)."""
    def mean(start: dict, metric: str) -> float:
        return sum(c[metric] for c in start.values()) / len(start)

    kicked = {it: mean(f["kicked"], "terminated") for it, f in figures.items()}
    best = min(kicked.values())
    tied = [it for it in figures if kicked[it] <= best + tie]
    return min(tied, key=lambda it: (mean(figures[it]["still"], "mpjpe_root_mm"), it))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--iterations", type=int, nargs="+", default=[2000, 2500, 2999],
                        help="candidate checkpoints (model_N.pt)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--tie", type=float, default=0.05)
    parser.add_argument("--ship", metavar="NAME", help="export the chosen one as the shipped policy NAME")
    parser.add_argument("--out", type=Path, help="the figures' JSON (default docs/results/contactmimic_ten/NAME.json)")
    parser.add_argument("--command", help="the command that trained it (default: the equivalent `contactmimic train`)")
    args = parser.parse_args()
    if args.command and not args.command.startswith("contactmimic "):
        # the shipped record's command is run as written (tests/test_shipped_policies.py); no env prefix
        parser.error(f"--command must start with 'contactmimic ' (no environment prefix), got {args.command!r}")
    config = json.loads((args.run_dir / "config.json").read_text())
    figures = {it: {s: means(evaluation(args.run_dir, it, s, args.episodes)) for s in STARTS} for it in args.iterations}
    chosen = choose(figures, args.tie)
    record = {
        "protocol": PROTOCOL,
        "chosen": (f"model_{chosen} of {args.run_dir}: of the candidates {args.iterations} the fewest kicked-start "
                   f"terminations (ties within {args.tie} by the lower still-start root-relative MPJPE), the rule of "
                   "docs/results/contactmimic_ten/README.md"),
        "candidates": {f"model_{it}": f for it, f in figures.items()},
        **figures[chosen],
    }
    print(json.dumps({"chosen": f"model_{chosen}", "kicked": figures[chosen]["kicked"]}))
    if not args.ship:
        return
    out = args.out or Path("docs/results/contactmimic_ten") / f"{args.ship}.json"
    write_json(record, out, indent=1)
    overrides = " ".join(f"--set {k}={json.dumps(v).lower() if isinstance(v, bool) else v}"
                         for k, v in (config.get("task_overrides") or {}).items())
    tc = config["train_cfg"]
    command = args.command or (f"contactmimic train {config['task']} --init-std {tc['init_std']} "
                               f"--iterations {tc['iterations']} --seed {tc['seed']} --num-envs {config['num_envs']} "
                               f"--num-threads 1 {overrides} --method {tc['method']}")
    command += f" (shipped: the checkpoint after {chosen + 1} iterations)"
    ship = Path(__file__).with_name("ship_policy.py")
    subprocess.run([sys.executable, str(ship), str(args.run_dir / f"model_{chosen}.pt"), args.ship,
                    "--command", command, "--results", str(out)], check=True)


if __name__ == "__main__":
    main()
