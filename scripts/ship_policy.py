"""Ship a trained policy in the package: export CHECKPOINT to ``src/contactmimic/policies/NAME.onnx``
(with its metadata) and write ``NAME.json`` beside it: the command that trained it, its training and
task config, its iteration and env steps, and the figures it scored (``--results``, a JSON file).
A G1 policy's record also holds ``reproduce``: a short seeded ``eval-contact`` of the shipped file
(``REPRODUCE``) and its figures, which ``tests/test_shipped_policies.py`` recomputes (within the rounding
a CPU of another family brings: its docstring). ``scripts/record_reproduction.py`` adds another
machine's exact figures to the records.

    .venv/bin/python scripts/ship_policy.py runs/demo/train/drawer_wide/pica_s0/model_60.pt pica-drawer_wide \
        --command "contactmimic bench dragmesh --preset demo"
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path

from contactmimic.atomic import write_json
from contactmimic.eval.reproduction import numeric_fingerprint
from contactmimic.policies import SHIPPED_DIR
from contactmimic.rl.runner import load_checkpoint
from contactmimic.runs.export import export_onnx

REPRODUCE = {"episodes": 2, "start": "still", "conditions": ("original-on", "original-off")}
REPRODUCED = ("terminated", "mpjpe_root_mm", "mpjpe_global_mm", "contact_steps_motion", "contact_steps_other")


def reproduce_metrics(name: str) -> dict:
    """The shipped policy ``name`` through ``REPRODUCE`` on this machine: condition -> means, 3 decimals."""
    from contactmimic.eval.contact_eval import evaluate_contact

    results = evaluate_contact({"shipped": [str(SHIPPED_DIR / f"{name}.onnx")]}, num_threads=1, **REPRODUCE)
    return {r["condition"]: {k: round(r["metrics"][k]["mean"], 3) for k in REPRODUCED
                             if r["metrics"].get(k) is not None} for r in results["results"]}


def reproduce_block(name: str) -> dict:
    """The command, its reference figures and this machine's entry under ``machines`` (the same figures
    with its fingerprint: ``contactmimic.eval.reproduction``)."""
    metrics = reproduce_metrics(name)
    command = (f"contactmimic eval-contact --method shipped={name} --episodes {REPRODUCE['episodes']} "
               f"--start {REPRODUCE['start']} --conditions {' '.join(REPRODUCE['conditions'])}")
    return {"command": command, "metrics": metrics,
            "machines": [{"fingerprint": numeric_fingerprint(), "metrics": metrics}]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("name")
    parser.add_argument("--command", required=True, help="the command that trained it")
    parser.add_argument("--results", type=Path, help="a JSON file of the figures it scored")
    parser.add_argument("--num-envs", type=int, help="worlds per iteration (default: the run's)")
    args = parser.parse_args()
    data = load_checkpoint(args.checkpoint)
    run = data["run"]
    onnx = export_onnx(args.checkpoint, SHIPPED_DIR / f"{args.name}.onnx")
    iteration = int(data["iter"])
    num_envs = args.num_envs or run.get("num_envs")
    steps = run["train_cfg"]["num_steps_per_env"]
    record = {
        "name": args.name, "task": run["task"], "task_overrides": run.get("task_overrides") or {},
        "iteration": iteration, "env_steps": (iteration + 1) * num_envs * steps if num_envs else None,
        "num_envs": num_envs, "train_cfg": run["train_cfg"], "command": args.command,
        "source_checkpoint": str(args.checkpoint), "shipped": datetime.date.today().isoformat(),
        "onnx_bytes": onnx.stat().st_size,
        "results": json.loads(args.results.read_text()) if args.results else None,
    }
    if run["task"].startswith("motion-"):
        record["reproduce"] = reproduce_block(args.name)
    write_json(record, SHIPPED_DIR / f"{args.name}.json", indent=1)
    print(json.dumps({"onnx": str(onnx), "bytes": record["onnx_bytes"]}))


if __name__ == "__main__":
    main()
