"""Choose a G1 training's shipped checkpoint by the ten-motion study's rule and ship it
(docs/results/contactmimic_ten/README.md).

Each candidate (the 2000th, 2500th and 3000th checkpoints by default) runs the contact protocol on
the original clip, command on and off, 16 episodes each, from both starts (``kicked``: training's
start noise, the protocol's default; ``still``: mjlab's play mode). The rule: the fewest kicked-start
terminations (mean of on and off), ties within ``--tie`` broken by the lower still-start root-relative
MPJPE. An evaluation already on disk (``RUN_DIR/eval/curve_model_N[_still].json``, the files
``scripts/tracking_curves.py`` writes) is not redone. ``--ship NAME`` then exports the chosen one with
``scripts/ship_policy.py`` and writes ``--out`` (default docs/results/contactmimic_ten/NAME.json).

The rule from the fifth motion of the 256-world recipe on (the README, written 2026-12-25 before those runs):
``--episodes 64 --prefer-switch --against src/contactmimic/policies/NAME.onnx`` on the checkpoints 400-749.
``--prefer-switch`` keeps only the candidates whose motion's pairs switch from the kicked start (command on's
95 % CI above off's) when any does; ``--against`` evaluates the shipped policy on the same protocol and prints
the replacement verdict (``replacement``; see ``replaces``).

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
SWITCH_TIE = 0.03
"""Kicked terminations within this of the best tie under ``--prefer-switch`` (64 episodes per condition)."""
REPLACE_DROP = 0.05
"""The replacement rule's margin on kicked terminations (about 6 of 128 episodes)."""
REPLACE_MM = 10.0
PROTOCOL = ("eval-contact, 16 episodes per condition from the first frame, clean observations, original "
            "keypoints (docs/evaluation.md); kicked: training's start noise, still: mjlab's play mode")


def cache_path(run_dir: Path, stem: str, start: str, episodes: int) -> Path:
    """``run_dir/eval/curve_<stem>[_<start>][_e<episodes>].json``: the kicked start and 16 episodes unsuffixed,
    the names the earlier evaluations have."""
    return run_dir / "eval" / (f"curve_{stem}" + ("" if start == "kicked" else f"_{start}")
                               + ("" if episodes == 16 else f"_e{episodes}") + ".json")


def evaluation(run_dir: Path, iteration: int | Path, start: str, episodes: int) -> list[dict]:
    """The protocol's rows for ``model_<iteration>.pt`` (or a shipped policy's ONNX path) from ``start``, cached
    under ``run_dir/eval`` (a shipped policy's as ``curve_against_<name>...``)."""
    ckpt = iteration if isinstance(iteration, Path) else run_dir / f"model_{iteration}.pt"
    if not ckpt.is_file():
        raise SystemExit(f"choose_checkpoint: {ckpt} does not exist; the run's checkpoints: "
                         f"{sorted(p.name for p in run_dir.glob('model_*.pt'))[-3:]} ...")
    stem = f"against_{ckpt.stem}" if isinstance(iteration, Path) else ckpt.stem
    path = cache_path(run_dir, stem, start, episodes)
    if not path.is_file():
        save_results(evaluate_contact({"candidate": [str(ckpt)]}, episodes=episodes, num_threads=1, start=start,
                                      conditions=("original-on", "original-off")), path)
    return json.loads(path.read_text())["results"]


def means(rows: list[dict]) -> dict[str, dict[str, float]]:
    """Per condition the metrics' means, and the motion's pairs' 95 % CI (``contact_steps_motion_ci95``)."""
    out = {}
    for r in rows:
        out[r["condition"]] = {m: round(r["metrics"][m]["mean"], 3) for m in METRICS if r["metrics"].get(m) is not None}
        ci = (r["metrics"].get("contact_steps_motion") or {}).get("ci95")
        if ci is not None:
            out[r["condition"]]["contact_steps_motion_ci95"] = [round(v, 3) for v in ci]
    return out


def switches(start: dict[str, dict]) -> bool:
    """The command switches the motion's pairs: command on's 95 % CI wholly above off's."""
    on, off = (start.get(c, {}).get("contact_steps_motion_ci95") for c in ("original-on", "original-off"))
    return bool(on and off) and on[0] > off[1]


def _mean(start: dict, metric: str) -> float:
    return sum(c[metric] for c in start.values()) / len(start)


def choose_switching(figures: dict[int, dict[str, dict]], tie: float = SWITCH_TIE) -> int:
    """``--prefer-switch``: the rule above over the candidates that switch from the kicked start, or over all
    of them when none does."""
    switching = {it: f for it, f in figures.items() if switches(f["kicked"])}
    return choose(switching or figures, tie)


def replaces(mine: dict[str, dict], shipped: dict[str, dict]) -> dict:
    """The replacement rule from the fifth motion on (both on the same protocol): at most ``REPLACE_MM`` above the
    shipped one's still-start root-relative MPJPE, and either it switches where the shipped one does not (its
    kicked terminations at most ``REPLACE_DROP`` above), or both switch or neither does and its kicked
    terminations are at least ``REPLACE_DROP`` lower. A candidate that does not switch never replaces one that
    does."""
    fig = {name: {"switches": switches(f["kicked"]), "kicked_terminated": round(_mean(f["kicked"], "terminated"), 3),
                  "still_mpjpe_root_mm": round(_mean(f["still"], "mpjpe_root_mm"), 1)}
           for name, f in (("chosen", mine), ("shipped", shipped))}
    a, b = fig["chosen"], fig["shipped"]
    mpjpe_ok = a["still_mpjpe_root_mm"] <= b["still_mpjpe_root_mm"] + REPLACE_MM
    if a["switches"] and not b["switches"]:
        falls_ok = a["kicked_terminated"] <= b["kicked_terminated"] + REPLACE_DROP
    elif a["switches"] == b["switches"]:
        falls_ok = a["kicked_terminated"] <= b["kicked_terminated"] - REPLACE_DROP
    else:
        falls_ok = False
    return fig | {"replaces": mpjpe_ok and falls_ok}


def choose(figures: dict[int, dict[str, dict]], tie: float) -> int:
    """The rule: fewest kicked-start terminations (mean over conditions), ties within ``tie`` broken by the
    lower still-start root-relative MPJPE (mean over conditions)."""
    kicked = {it: _mean(f["kicked"], "terminated") for it, f in figures.items()}
    best = min(kicked.values())
    tied = [it for it in figures if kicked[it] <= best + tie]
    return min(tied, key=lambda it: (_mean(figures[it]["still"], "mpjpe_root_mm"), it))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--iterations", type=int, nargs="+", default=[2000, 2500, 2999],
                        help="candidate checkpoints (model_N.pt)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--tie", type=float, help=f"(default 0.05; {SWITCH_TIE} with --prefer-switch)")
    parser.add_argument("--prefer-switch", action="store_true",
                        help="choose among the candidates whose command switches the motion's pairs, if any")
    parser.add_argument("--against", type=Path, metavar="ONNX",
                        help="the shipped policy: evaluated on the same protocol, the replacement verdict printed")
    parser.add_argument("--ship", metavar="NAME", help="export the chosen one as the shipped policy NAME")
    parser.add_argument(
        "--out",
        type=Path,
        help="the whole record (with --ship: default docs/results/contactmimic_ten/NAME.json; without: if given)",
    )
    parser.add_argument("--command", help="the command that trained it (default: the equivalent `contactmimic train`)")
    args = parser.parse_args()
    if args.command and not args.command.startswith("contactmimic "):
        # the shipped record's command is run as written (tests/test_shipped_policies.py); no env prefix
        parser.error(f"--command must start with 'contactmimic ' (no environment prefix), got {args.command!r}")
    if args.against is not None and args.against.suffix != ".onnx":
        parser.error(f"--against takes a shipped policy's .onnx file, got {str(args.against)!r}")
    if not (args.run_dir / "config.json").is_file():
        parser.error(f"{args.run_dir} has no config.json; pass a training run directory (runs/.../train/NAME_sN)")
    tie = args.tie if args.tie is not None else (SWITCH_TIE if args.prefer_switch else 0.05)
    config = json.loads((args.run_dir / "config.json").read_text())
    figures = {it: {s: means(evaluation(args.run_dir, it, s, args.episodes)) for s in STARTS} for it in args.iterations}
    chosen = choose_switching(figures, tie) if args.prefer_switch else choose(figures, tie)
    pool = "of those whose command switches the motion's pairs (if any) " if args.prefer_switch else ""
    record = {
        "protocol": PROTOCOL.replace("16 episodes", f"{args.episodes} episodes"),
        "chosen": (f"model_{chosen} of {args.run_dir}: of the candidates {args.iterations} {pool}the fewest "
                   f"kicked-start terminations (ties within {tie} by the lower still-start root-relative MPJPE), "
                   "the rule of docs/results/contactmimic_ten/README.md"),
        "candidates": {f"model_{it}": f for it, f in figures.items()},
        **figures[chosen],
    }
    kicked = figures[chosen]["kicked"]
    line = {"chosen": f"model_{chosen}", "kicked": kicked, "switches": switches(kicked)}
    if args.against is not None:
        shipped = {s: means(evaluation(args.run_dir, args.against, s, args.episodes)) for s in STARTS}
        line["replacement"] = replaces(figures[chosen], shipped) | {"shipped_policy": str(args.against)}
        record["shipped_on_this_protocol"] = shipped | {"policy": str(args.against)}
    print(json.dumps(line))
    if not args.ship:
        if args.out is not None:  # the whole record (every candidate from both starts) without shipping
            write_json(record, args.out, indent=1)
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
