"""Fork a training at one checkpoint into arms that differ by task overrides, and continue each: the
test of a lever on the state a long run was in just before something went wrong (the wipe's
value-loss blowups: docs/results/tracking_recipe/, fifth round).

    .venv/bin/python scripts/resume_arms.py runs/contact_wipe_whiteboard/train/keypoint_s2/model_1900.pt \\
        --arm raw --arm saturated:action_saturation=true --iterations 2050 --out runs/satur

Each arm is a run directory under ``--out`` holding a copy of the checkpoint whose run record carries
the arm's overrides (a resume refuses overrides other than the run's, so they are written into it),
then ``contactmimic train --resume`` continues it. Arms already at ``--iterations`` are not redone.
Prints one JSON line per arm with ``scripts/training_health.py``'s figures over the resumed
iterations. The arms run one after the other, one thread each.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from training_health import health


def parse_arm(text: str) -> tuple[str, dict]:
    """``NAME[:KEY=VALUE,...]`` as (name, task overrides), the values read as ``train --set`` reads them."""
    from contactmimic.registry import parse_overrides

    name, _, rest = text.partition(":")
    return name, parse_overrides([item for item in rest.split(",") if item], flag=f"resume_arms: --arm {name}")


def make_arm(checkpoint: Path, out: Path, overrides: dict) -> Path:
    import torch

    from contactmimic.atomic import write_json

    out.mkdir(parents=True, exist_ok=True)
    target = out / checkpoint.name
    if not any(out.glob("model_*.pt")):
        saved = torch.load(checkpoint, weights_only=False)
        saved["run"]["task_overrides"] = {**(saved["run"].get("task_overrides") or {}), **overrides}
        torch.save(saved, target)
        config = json.loads((checkpoint.parent / "config.json").read_text())
        write_json({**config, "task_overrides": saved["run"]["task_overrides"]}, out / "config.json", indent=2)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--arm", action="append", required=True, help="NAME[:KEY=VALUE,...]")
    parser.add_argument("--iterations", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if not args.checkpoint.is_file():
        raise SystemExit(f"resume_arms: {args.checkpoint} is not a checkpoint file.")
    from contactmimic.errors import ConfigError

    try:
        arms = [parse_arm(text) for text in args.arm]
    except ConfigError as err:
        raise SystemExit(str(err)) from None
    for name, overrides in arms:
        run = make_arm(args.checkpoint, args.out / name, overrides)
        cli = Path(sys.executable).with_name("contactmimic")
        subprocess.run([str(cli), "train", "resumed", "--resume", str(run), "--iterations", str(args.iterations),
                        "--num-threads", "1"], check=True, stdout=subprocess.DEVNULL)
        print(json.dumps({"arm": name, "overrides": overrides, **health(run)}))


if __name__ == "__main__":
    main()
