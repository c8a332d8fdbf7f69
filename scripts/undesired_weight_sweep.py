"""Short curves for the undesired-contact weight of the CONTACTMimic tracking task (issue 20).

Fine-tunes one trained checkpoint for ``--iterations`` more at each weight (the same budget for
each, so the control is the weight it was trained with), then runs the contact protocol on the
original clip and prints one JSON line per weight: steps in contact on any pair, on the motion's
pairs and on other pairs, with the command on and off, MPJPE and terminations. Resumable: a weight
whose fine-tune or evaluation is on disk is not redone.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/undesired_weight_sweep.py \
        --checkpoint \
        docs/results/contact_lean_against_table/state_estimation/checkpoints/contactmimic_s0/model_1499.pt \
        --weights -0.1 -1.0 --iterations 300 --out runs/undesired_sweep
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
from dataclasses import replace
from pathlib import Path

import torch

from contactmimic.atomic import replacing
from contactmimic.eval.contact_eval import evaluate_contact, save_results
from contactmimic.rl.configs import TrainCfg
from contactmimic.rl.runner import latest_checkpoint, load_checkpoint
from contactmimic.runs.train import train

METRICS = ("contact_steps", "contact_steps_motion", "contact_steps_other", "mpjpe_root_mm", "mpjpe_global_mm",
           "terminated")


def fine_tune(checkpoint: Path, weight: float, iterations: int, run_dir: Path) -> Path:
    """The checkpoint continued for ``iterations`` at ``weight`` in ``run_dir`` (a copy whose run
    record carries the weight as a task override, so a resume keeps it)."""
    saved = load_checkpoint(checkpoint)
    if not list(run_dir.glob("model_*.pt")):
        run_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy(checkpoint.parent / "config.json", run_dir / "config.json")
        copy = {**saved, "run": {**saved["run"], "task_overrides": {
            **(saved["run"].get("task_overrides") or {}), "undesired_contacts_weight": weight}}}
        with replacing(run_dir / checkpoint.name) as tmp:  # a kill mid-write leaves no half checkpoint
            torch.save(copy, tmp)
    cfg = replace(TrainCfg(**saved["run"]["train_cfg"]), iterations=int(saved["iter"]) + 1 + iterations)
    train(saved["run"]["task"], cfg, num_threads=1, run_dir=run_dir)
    return latest_checkpoint(run_dir)


def main() -> None:
    logging.basicConfig(level=logging.INFO)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--weights", type=float, nargs="+", required=True)
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--out", type=Path, default=Path("runs/undesired_sweep"))
    parser.add_argument("--start", default="kicked", help="the evaluation's start: kicked or still")
    parser.add_argument("--original-only", action="store_true", help="evaluate the original keypoints only")
    args = parser.parse_args()
    conditions = ("original-on", "original-off") if args.original_only else \
        ("original-on", "original-off", "inflated-on", "inflated-off")
    for weight in args.weights:
        run_dir = args.out / f"w{weight:g}"
        final = fine_tune(args.checkpoint, weight, args.iterations, run_dir)
        suffix = "" if args.start == "kicked" else f"_{args.start}"
        path = run_dir / f"eval_{final.stem}{suffix}{'_original' if args.original_only else ''}.json"
        if not path.is_file():
            save_results(evaluate_contact({"contactmimic": [str(final)]}, episodes=args.episodes, num_threads=1,
                                          start=args.start, conditions=conditions), path)
        results = json.loads(path.read_text())["results"]
        row = {"weight": weight, "checkpoint": str(final)}
        for r in results:
            if r["condition"].startswith("original"):
                for m in METRICS:
                    v = r["metrics"].get(m)
                    row[f"{r['condition']}.{m}"] = None if v is None else [round(v["mean"], 3)] + \
                        [round(c, 3) for c in v["ci95"]]
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
