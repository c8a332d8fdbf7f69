"""Short curves of the tracking recipe's levers (docs/results/tracking_recipe/).

Each lever is one training of ``motion-<motion>`` (CONTACTMimic unless the lever says otherwise)
from the registered recipe with the lever's changes, ``--iterations`` long, checkpoints every 50
iterations; every ``--eval-every`` iterations its checkpoint runs the contact protocol on the
original clip, command on and off (``eval.contact_eval``, 16 episodes from the first frame, clean
observations). One JSON line per lever and checkpoint: env steps, wall seconds of training up to
that checkpoint (the iterations' collection and update times, from TensorBoard), terminations, root-relative and global
MPJPE, the motion's pair on and off, other pairs. Resumable: a training continues from its last
checkpoint, an evaluation on disk is not redone. ``--existing NAME=RUN_DIR`` takes a lever's
training from a run made elsewhere (e.g. a long run of the same config, read up to ``--iterations``).

    OMP_NUM_THREADS=1 nice .venv/bin/python scripts/tracking_curves.py --levers ref fail --out runs/curves
"""

from __future__ import annotations

import argparse
import json
import logging
from dataclasses import replace
from pathlib import Path

from contactmimic.eval.contact_eval import evaluate_contact, save_results
from contactmimic.registry import get_task
from contactmimic.runs.train import train

LEVERS: dict[str, tuple[str, dict, dict, int]] = {
    # name: (task suffix, TrainCfg changes, task overrides, num_envs)
    "std1.0": ("", {"init_std": 1.0}, {}, 64),
    "std0.3": ("", {"init_std": 0.3}, {}, 64),
    "std0.3-long": ("", {"init_std": 0.3}, {}, 64),  # the same config, its long run read to 3000 iterations
    "ref": ("", {"init_std": 0.3}, {"action_mode": "reference"}, 64),
    "fail": ("", {"init_std": 0.3}, {"adaptive": {"failure_share": 0.3}}, 64),
    "envs128": ("", {"init_std": 0.3}, {}, 128),
    "fixed0.3": ("", {"fixed_std": 0.3}, {}, 64),  # the std held at 0.3 (the learned one drifts to 0.66 by 1500 its)
    "keypoint-std0.3": ("-keypoint", {"init_std": 0.3}, {}, 64),
    "half": ("", {"init_std": 0.3}, {"pose_std_scale": 0.5}, 64),  # mjlab's pose stds halved (0.15 m / 0.2 rad)
    "tight0.1": ("", {"init_std": 0.3}, {"tight_std": 0.1}, 64),  # loose terms kept, tight 0.1 m ones added
    "tight0.1-long": ("", {"init_std": 0.3}, {"tight_std": 0.1}, 64),  # the same, continued to 3000 iterations
    "still-long": ("", {"init_std": 0.3}, {"start_noise": "still"}, 64),  # trained from mjlab's play-mode start
    "maxstd0.4-long": ("", {"init_std": 0.3, "max_std": 0.4}, {}, 64),  # the learned std bounded at 0.4
    "feet0.1": ("", {"init_std": 0.3}, {"feet_std": 0.1}, 64),  # the feet's world positions, std 0.1 m
    "nopush-long": ("", {"init_std": 0.3}, {"push_scale": 0.0}, 64),  # no pushes (the rest of the randomization kept)
    "torsoterm-long": ("", {"init_std": 0.3}, {"support_termination": ("torso_link",)}, 64),  # the torso's
    # uncommanded contact ends the episode
    "contact0.5": ("", {"init_std": 0.3}, {"contact_reward_scale": 0.5}, 64),  # the contact rewards halved
    "deploy-long": ("", {"init_std": 0.3}, {"state_estimation": False}, 64),  # the actor on IMU and encoders only
    "deploy": ("", {"init_std": 0.3}, {"state_estimation": False}, 64),  # the registered (deployable) recipe
    "sparse1.0": ("", {"init_std": 0.3}, {"state_estimation": False, "sparse_lambda": 1.0}, 64),  # label
    # matching as TPR - FPR, the study's code's tp_fp mode for sparse-contact motions (sixth round)
    "contact2.0": ("", {"init_std": 0.3}, {"state_estimation": False, "contact_reward_scale": 2.0}, 64),  # both
    # contact rewards doubled: the sparse term's contrast without its shift (seventh round)
    "deploy-fail": ("", {"init_std": 0.3}, {"state_estimation": False, "adaptive": {"failure_share": 0.3}}, 64),  # the
    # deployable recipe with 30 % of starts one bin before a recent failure (single support: step foot on chair)
    "deploy-lead0.4": ("", {"init_std": 0.3}, {"state_estimation": False, "balance_lead_s": 0.4}, 64),  # the
    # deployable recipe on the clips authored with their CoM planned 0.4 s ahead of each change of support
    # (motion.anticipation; single support: step foot on chair)
    "deploy-plan": ("", {"init_std": 0.3}, {"state_estimation": False, "balance_lead_s": 0.4, "paired_on_feet": True},
                    64),  # the CoM planned 0.4 s ahead and carried by the pelvis (motion.anticipation), the
    # inflated variant balanced on the stance foot (its foot hovers over the seat: the original's CoM is not its own)
    "deploy-maskpart": ("", {"init_std": 0.3}, {"state_estimation": False,
                                                "augment": {"mask": 0.3, "mask_touched": True}}, 64),  # one of the
    # parts the clip touches switched off in 0.3 of resets (registered: any of the scene's P parts in 0.1),
    # so "sit, but do not lean" is seen as often as the whole "off" (docs/results/part_off/)
    "deploy-object0.1": ("", {"init_std": 0.3}, {"state_estimation": False, "object_std": 0.1}, 64),  # the free
    # prop's world position against the clip's, std 0.1 m, while the command asks for contact with it (pick up box)
    "onfeet": ("", {"init_std": 0.3}, {"state_estimation": False, "paired_on_feet": True}, 64),  # the deployable
    # recipe paired with the inflated variant balanced on the feet alone (a seated motion's "off" that can be held)
    "onfeet-torsoterm": ("", {"init_std": 0.3}, {"state_estimation": False, "paired_on_feet": True,
                                                 "support_termination": ("torso_link",)}, 64),  # and the torso's
    # uncommanded contact (the backrest) ends the episode
    "torso0.1": ("", {"init_std": 0.3}, {"state_estimation": False, "torso_std": 0.1}, 64),  # the deployable
    # recipe with the torso link's world position priced (std 0.1 m, weight 1.0): the chest's lean on the board
    "torso0.3": ("", {"init_std": 0.3}, {"state_estimation": False, "torso_std": 0.3}, 64),  # the same at
    # std 0.3 m, which still has a slope at the lean's 0.29 m (0.1 m is flat there)
    "feet0.1-torso0.3": ("", {"init_std": 0.3}, {"state_estimation": False, "feet_std": 0.1, "torso_std": 0.3},
                         64),  # both supports priced at once (eighth round): the feet alone moved the error to
    # the chest, the torso alone left the chest on the board (docs/results/error_by_body/: the feet carry it)
}
"""Each lever is the std-0.3 recipe (the issue's first probe) with one change; ``std1.0`` is mjlab's."""
STARTS = ("kicked", "still")
"""Every checkpoint runs the protocol from both starts (``tasks.humanoid.config.START_NOISE``); the
kicked rows keep their old keys (``on.terminated``), the still ones are prefixed (``still.on.terminated``)."""
ROWS = ("terminated", "mpjpe_root_mm", "mpjpe_global_mm", "contact_steps_motion", "contact_steps_other",
        "object_displacement", "object_lift")


def training_seconds(run_dir: Path) -> list[float]:
    """Cumulative wall seconds of the run's iterations (collection + update, from rsl_rl's TensorBoard
    scalars): a resumed run's idle time does not count, and an iteration longer than 10x the median
    (the run was paused inside it) counts as 10x the median."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    per_it: dict[int, float] = {}
    for events in sorted(run_dir.glob("events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        tags = acc.Tags()["scalars"]
        if "Perf/collection_time" not in tags:
            continue
        for tag in ("Perf/collection_time", "Perf/learning_time"):
            for e in acc.Scalars(tag):
                per_it[e.step] = per_it.get(e.step, 0.0) + e.value
    if not per_it:
        return []
    import statistics

    cap = 10 * statistics.median(per_it.values())  # an iteration the run was paused (SIGSTOP) in counts as 10x
    total, out = 0.0, []
    for it in sorted(per_it):
        total += min(per_it[it], cap)
        out.append(total)
    return out


def curve_rows(name: str, run_dir: Path, *, iterations: int, eval_every: int, episodes: int, num_envs: int,
               steps_per_env: int, part: str | None = None) -> list[dict]:
    """One row per evaluated checkpoint. ``part``: also the condition ``original-off:PART`` (rows
    ``offpart.*``), and every condition's share of steps on each touched part (``<cond>.part.<name>``)."""
    seconds = training_seconds(run_dir)
    rows = []
    for ckpt in sorted(run_dir.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1])):
        it = int(ckpt.stem.split("_")[1])  # model_N: saved after the update of iteration N (0-based)
        if it == 0 or it > iterations or (it % eval_every and it < iterations - 1):
            continue
        row = {"lever": name, "iteration": it + 1, "env_steps": (it + 1) * num_envs * steps_per_env,
               "wall_s": round(seconds[min(it, len(seconds) - 1)], 1) if seconds else None}
        for start in STARTS:
            path = run_dir / "eval" / (f"curve_{ckpt.stem}.json" if start == "kicked" else
                                       f"curve_{ckpt.stem}_{start}.json")
            paths = {path: ("original-on", "original-off")}
            if part:  # its own file, so a curve evaluated before keeps its two conditions' file
                paths[path.with_name(path.stem + f"_off-{part.replace('/', '_')}.json")] = (f"original-off:{part}",)
            prefix = "" if start == "kicked" else f"{start}."
            for p, conditions in paths.items():
                if not p.is_file():
                    save_results(evaluate_contact({name: [str(ckpt)]}, episodes=episodes, num_threads=1, start=start,
                                                  conditions=conditions), p)
                for r in json.loads(p.read_text())["results"]:
                    cond = r["condition"].split("-")[1]
                    cond = "offpart" if ":" in cond else cond
                    for m in ROWS:
                        v = r["metrics"].get(m)
                        row[f"{prefix}{cond}.{m}"] = None if v is None else round(v["mean"], 4)
                    for k, v in r["metrics"].items():
                        if k.startswith("contact_steps_part:"):
                            key = f"{prefix}{cond}.part.{k.split(':', 1)[1]}"
                            row[key] = None if v is None else round(v["mean"], 4)
        rows.append(row)
    return rows


def plot_curves(out: Path, names: list[str], start: str = "kicked") -> Path:
    """``curves.png`` (kicked start) or ``curves_<start>.png``: terminations, root-relative MPJPE and
    the command gap of every lever's rows, against env steps (top) and wall seconds of training
    (bottom). Rows without that start's keys are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = "" if start == "kicked" else f"{start}."
    rows = {n: [r for r in (json.loads(line) for line in (out / f"{n}.jsonl").read_text().splitlines())
                if r.get(f"{p}on.terminated") is not None]
            for n in names if (out / f"{n}.jsonl").is_file()}
    panels = (("terminated (on/off mean)", lambda r: (r[f"{p}on.terminated"] + r[f"{p}off.terminated"]) / 2),
              ("root-relative MPJPE (mm)", lambda r: (r[f"{p}on.mpjpe_root_mm"] + r[f"{p}off.mpjpe_root_mm"]) / 2),
              ("command gap (motion pair on - off)",
               lambda r: (r[f"{p}on.contact_steps_motion"] or 0) - (r[f"{p}off.contact_steps_motion"] or 0)))
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    for row, (xkey, xlabel) in enumerate((("env_steps", "env steps"), ("wall_s", "wall seconds of training"))):
        for col, (title, value) in enumerate(panels):
            ax = axes[row, col]
            for k, (name, rs) in enumerate(rows.items()):
                ax.plot([r[xkey] for r in rs], [value(r) for r in rs], marker="os^Dv<>"[k % 7],
                        linestyle=("-", "--", ":", "-.")[k % 4], label=name)
            ax.set_xlabel(xlabel)
            ax.set_title(f"{title}, {start} start", fontsize=9)
            if row == 0 and col == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / ("curves.png" if start == "kicked" else f"curves_{start}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    logging.basicConfig(level=logging.INFO)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levers", nargs="+", default=list(LEVERS), choices=list(LEVERS))
    parser.add_argument("--motion", default="wipe_whiteboard")
    parser.add_argument("--iterations", type=int, default=400)
    parser.add_argument("--eval-every", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--existing", nargs="*", default=[], help="NAME=RUN_DIR")
    parser.add_argument("--out", type=Path, default=Path("runs/tracking_curves"))
    parser.add_argument("--part", default=None, help="also evaluate original-off:PART (one part's contacts off)")
    parser.add_argument("--plot-only", action="store_true", help="only draw curves.png from the .jsonl rows")
    args = parser.parse_args()
    if args.plot_only:
        for start in STARTS:
            print(plot_curves(args.out, args.levers, start))
        return
    existing = dict(item.split("=", 1) for item in args.existing)
    for name in args.levers:
        suffix, changes, overrides, num_envs = LEVERS[name]
        task = f"motion-{args.motion}{suffix}"
        iterations = args.iterations * 64 // num_envs  # the same env steps for every lever
        run_dir = Path(existing[name]) if name in existing else args.out / name
        if name not in existing:
            cfg = replace(get_task(task).recipe(), iterations=iterations, seed=args.seed, **changes)
            train(task, cfg, num_envs=num_envs, num_threads=1, run_dir=run_dir, task_overrides=overrides or None)
        rows = curve_rows(name, run_dir, iterations=iterations, eval_every=args.eval_every * 64 // num_envs,
                          episodes=args.episodes, num_envs=num_envs, steps_per_env=24, part=args.part)
        out = args.out / f"{name}.jsonl"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("".join(json.dumps(r) + "\n" for r in rows))
        for r in rows:
            print(json.dumps(r), flush=True)
    for start in STARTS:
        plot_curves(args.out, args.levers, start)


if __name__ == "__main__":
    main()
