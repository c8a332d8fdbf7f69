"""Average the actor's weights over a training's late checkpoints (stochastic weight averaging,
Izmailov et al. 2018; for RL policies, Nikishin et al. 2018), post hoc: no training.

PPO's checkpoints here oscillate (the falls swing by up to 0.76 between neighbours on the wipe), so the
last checkpoint is one draw of a moving policy; the mean of several late ones may sit nearer the
middle of where it moves. Each floating-point entry of the actor's state (layers, the learned std and
the observation normalizer's mean and variance) is the mean over the checkpoints, the normalizer's
std recomputed from the mean variance and its count the last one's; everything else (critic,
optimizer, run config) is the last checkpoint's, so the result loads, evaluates and exports as any
checkpoint. Written here rather than with ``torch.optim.swa_utils.AveragedModel`` because that
averages a live module during training; these are finished checkpoints on disk.

    .venv/bin/python scripts/average_checkpoints.py RUN --first 2500 --out RUN/model_swa2500.pt
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path


def checkpoints_from(run: Path, first: int) -> list[Path]:
    """``model_<N>.pt`` of ``run`` with N >= first, in iteration order."""
    found = []
    for path in run.glob("model_*.pt"):
        match = re.fullmatch(r"model_(\d+)\.pt", path.name)
        if match and int(match.group(1)) >= first:
            found.append((int(match.group(1)), path))
    return [p for _, p in sorted(found)]


def average(paths: list[Path]) -> dict:
    """The averaged checkpoint dict (see the module docstring)."""
    import torch

    loaded = [torch.load(p, map_location="cpu", weights_only=False) for p in paths]
    out = dict(loaded[-1])
    actor = {}
    for key, last in loaded[-1]["actor_state_dict"].items():
        if torch.is_floating_point(last) and not key.endswith(".count"):
            actor[key] = torch.stack([c["actor_state_dict"][key] for c in loaded]).mean(dim=0)
        else:
            actor[key] = last
    for key in actor:
        if key.endswith("obs_normalizer._std"):
            actor[key] = torch.sqrt(actor[key.replace("._std", "._var")])
    out["actor_state_dict"] = actor
    out["averaged_from"] = [p.name for p in paths]
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a training's run folder (model_<N>.pt files)")
    parser.add_argument("--first", type=int, required=True, help="the first iteration averaged")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    paths = checkpoints_from(args.run, args.first) if args.run.is_dir() else []
    if len(paths) < 2:
        print(f"average_checkpoints.py: fewer than two checkpoints from {args.first} in {args.run}", file=sys.stderr)
        return 2
    import torch

    from contactmimic.atomic import replacing

    with replacing(args.out) as tmp:
        torch.save(average(paths), tmp)
    print(json.dumps({"out": str(args.out), "averaged": [p.name for p in paths]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
