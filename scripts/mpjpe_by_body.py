"""Where a G1 policy's tracking error sits: the root-relative error of each tracked body, the same
figure with each step's heading fitted out (the posture alone), the whole body's heading offset,
the pelvis's own (its hip axis against the reference's) and its height against the reference's.

The headline root-relative MPJPE (``contactmimic.eval.humanoid.mpjpe``, PHC's convention: the
pelvis's position subtracted, no rotation) charges a pelvis turned off the reference's heading to
every body at its distance from the pelvis; the yaw-aligned figure says how much of the error is
that turn and how much is the posture. Runs the evaluation protocol's env (``condition_env``: the
training's task and settings, no randomization, clean observations) for one policy file.

    .venv/bin/python scripts/mpjpe_by_body.py wipe_whiteboard \
        --condition original-on --episodes 16 --start still --out runs/wipe_by_body.json
    .venv/bin/python scripts/mpjpe_by_body.py --table docs/results/error_by_body
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def by_body(policy: str, *, condition: str, episodes: int, start: str, num_threads: int | None) -> dict:
    from contactmimic.eval import humanoid as metrics
    from contactmimic.eval.contact_eval import condition_env, record_episodes
    from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

    _, env, actor = condition_env(policy, condition, episodes=episodes, num_threads=num_threads, start=start)
    try:
        logs = record_episodes(env, lambda obs: actor(obs), seed=1000)
    finally:
        env.close()
    root = TRACKED_BODIES.index("pelvis")
    per_body = np.stack([metrics.root_relative_error_by_body(g.body_pos, g.reference_pos, root) for g in logs])
    rel = [metrics.mpjpe(g.body_pos, g.reference_pos, root)[1] for g in logs]
    aligned = [metrics.yaw_aligned_root_error(g.body_pos, g.reference_pos, root) for g in logs]
    yaw = [np.degrees(np.abs(metrics.yaw_alignment(g.body_pos, g.reference_pos, root))).mean() for g in logs]
    hips = TRACKED_BODIES.index("left_hip_roll_link"), TRACKED_BODIES.index("right_hip_roll_link")
    pelvis_yaw = [np.degrees(np.abs(metrics.axis_yaw_offset(g.body_pos, g.reference_pos, *hips))).mean() for g in logs]
    height = [(g.body_pos[:, root, 2] - g.reference_pos[:, root, 2]).mean() * 1000.0 for g in logs]
    return {
        "policy": str(policy),
        "condition": condition,
        "start": start,
        "episodes": episodes,
        "terminated": float(np.mean([g.terminated for g in logs])),
        "mpjpe_root_mm": float(np.mean(rel)),
        "mpjpe_root_yaw_aligned_mm": float(np.mean(aligned)),
        "heading_offset_deg": float(np.mean(yaw)),
        "pelvis_yaw_offset_deg": float(np.mean(pelvis_yaw)),
        "pelvis_height_offset_mm": float(np.mean(height)),
        "by_body_mm": {name: float(v) * 1000.0 for name, v in zip(TRACKED_BODIES, per_body.mean(axis=0), strict=True)},
    }


def _short(body: str) -> str:
    return (
        body.replace("_link", "")
        .replace("_roll", "")
        .replace("_yaw", "")
        .replace("left_", "L ")
        .replace("right_", "R ")
    )


def table(folder: Path) -> str:
    """One row per result JSON in ``folder`` (as ``--out`` writes them): the headline and the
    yaw-aligned error, the headings, the pelvis's height, the legs' and arms' means and the worst body."""
    lines = [
        "| policy | terminated | root-rel. (mm) | yaw-aligned (mm) | body heading off (deg) "
        "| pelvis heading off (deg) | pelvis height off (mm) | legs (mm) | arms (mm) | worst body (mm) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for path in sorted(folder.glob("*.json")):
        d = json.loads(path.read_text())
        b = d["by_body_mm"]
        legs = np.mean([v for k, v in b.items() if any(w in k for w in ("hip", "knee", "ankle"))])
        arms = np.mean([v for k, v in b.items() if any(w in k for w in ("shoulder", "elbow", "wrist"))])
        worst = max(b, key=b.get)
        lines.append(
            f"| {path.stem} | {d['terminated']:.2f} | {d['mpjpe_root_mm']:.0f} | {d['mpjpe_root_yaw_aligned_mm']:.0f} "
            f"| {d['heading_offset_deg']:.0f} | {d['pelvis_yaw_offset_deg']:.0f} | {d['pelvis_height_offset_mm']:+.0f} "
            f"| {legs:.0f} | {arms:.0f} | {_short(worst)} {b[worst]:.0f} |"
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", nargs="?", help="an ONNX file, a torch checkpoint (model_<N>.pt) or a shipped name")
    parser.add_argument("--table", type=Path, help="print the table of a folder of results instead")
    parser.add_argument("--condition", default="original-on")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--start", default="still", help="kicked (training's) or still")
    parser.add_argument("--num-threads", type=int, default=1)
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args()
    if args.table is not None:
        if not args.table.is_dir():
            print(f"mpjpe_by_body.py: no such folder: {args.table}", file=sys.stderr)
            return 2
        print(table(args.table))
        return 0
    from contactmimic.errors import ConfigError
    from contactmimic.motion.augment import split_condition
    from contactmimic.policies import resolve_policy
    from contactmimic.tasks.humanoid.config import START_NOISE

    try:
        if args.policy is None:
            raise ConfigError("give a policy: a .pt or .onnx file or a shipped policy's name (or --table DIR).")
        policy = resolve_policy(args.policy)
        split_condition(args.condition)
        if args.start not in START_NOISE:
            raise ConfigError(f"unknown start {args.start!r}; valid: {sorted(START_NOISE)}.")
    except ConfigError as err:
        print(f"mpjpe_by_body.py: {err}", file=sys.stderr)
        return 2
    result = by_body(
        str(policy), condition=args.condition, episodes=args.episodes, start=args.start, num_threads=args.num_threads
    )
    text = json.dumps(result, indent=2)
    if args.out:
        from contactmimic.atomic import write_json

        write_json(result, args.out, indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
