"""Where a G1 training's own curve points for its falls: the env steps at which the trend of its training
episodes' fall hazard would reach the issue's bar (terminated <= 0.10), if it held.

The issue asks, where the budget cannot reach a target, how far it got and what the curves project. The
protocol measures a checkpoint's falls on whole clips; the training log has them on every iteration,
but for episodes that start anywhere in the clip (rsl_rl logs, per iteration, the share of the ending
episodes each termination ended, and the mean episode length in control steps). So the per-step fall
hazard is the quantity the two share:

    h = (1 - share ended by motion_end) / mean episode length          falls per control step
    p = 1 - exp(-h T)                                                   a whole clip of T control steps

The second line holds if the hazard were the same at every phase of the clip and in training as in the
protocol. Neither is so (training starts its episodes where they fail most, and the seated motions fall at
the sit-down): on the 256-world runs the training hazard gives p about 0.5-0.6 where the protocol measures
0.19-0.22 (`p_train_at_end` against `terminated`). So the projection is relative: the protocol's hazard
is taken to fall in proportion with the training one, and the bar is reached when the training hazard
has dropped by the factor log(1 - 0.10) / log(1 - terminated). The trend is a power law, log h linear in
log env steps, fitted on the last half of the run's iterations (after the first rise the curves look
like that; a fit over all of them would be dominated by the first climb), so that factor costs
factor ** (-1 / slope) times the env steps so far. The range is a block bootstrap over 25-iteration
blocks of that half. A slope at or above zero means the curve does not point at the bar at all: printed
as null, not extrapolated, as is a projection beyond 1e15 times the env steps so far.

    .venv/bin/python scripts/fall_projection.py \
        runs/contact_sit_and_squat_envs256_sym/train/contactmimic_s0=0.19 --plot fall_projection.png

Prints one JSON line per run. Written here rather than taken from a library: it is a fit of two
TensorBoard scalars, numpy's least squares on their logs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from tracking_curves import training_seconds
from training_curve import scalars

BAR = 0.10
BLOCK_ITERATIONS = 25
HAZARD_FLOOR = 1e-6  # an iteration with no fall at all: a hazard of one fall in a million steps, not log(0)


def fall_hazard(motion_end_share: np.ndarray, mean_length: np.ndarray) -> np.ndarray:
    """(I,) falls per control step of each iteration's ending episodes (see the module docstring)."""
    if np.any(mean_length <= 0):
        raise ValueError("mean episode length must be > 0 in every iteration.")
    return np.maximum((1.0 - motion_end_share) / mean_length, HAZARD_FLOOR)


def clip_fall_probability(hazard: float, clip_steps: float) -> float:
    """P(a whole clip of ``clip_steps`` control steps falls) at a constant per-step ``hazard``."""
    return 1.0 - math.exp(-hazard * clip_steps)


def hazard_drop_to_bar(terminated: float, bar: float = BAR) -> float:
    """The factor (< 1) by which a constant hazard must drop to take a whole clip's fall probability from
    ``terminated`` to ``bar``."""
    if not 0.0 < terminated < 1.0:
        raise ValueError(f"terminated must be in (0, 1), got {terminated}.")
    return math.log1p(-bar) / math.log1p(-terminated)


def fit_power_law(env_steps: np.ndarray, hazard: np.ndarray) -> tuple[float, float]:
    """(slope, intercept) of log h = slope * log env_steps + intercept, least squares."""
    slope, intercept = np.polyfit(np.log(env_steps), np.log(hazard), 1)
    return float(slope), float(intercept)


def steps_multiple(slope: float, hazard_factor: float) -> float | None:
    """How many times the env steps so far the trend needs to scale its hazard by ``hazard_factor``;
    None when it does not decline or the multiple passes 1e15 (a trend that flat points nowhere)."""
    if hazard_factor >= 1.0:
        return 1.0
    if slope >= 0:
        return None
    log_multiple = math.log(hazard_factor) / slope
    return None if log_multiple > math.log(1e15) else math.exp(log_multiple)


def project(env_steps: np.ndarray, hazard: np.ndarray, clip_steps: float, terminated: float, *,
            seed: int = 0, draws: int = 1000) -> dict:
    """The trend's fit on the last half, the clip's fall probability the raw training hazard gives at the
    last iteration (the model's calibration), and the env steps where the protocol's terminations would
    reach the bar, with a block-bootstrap range."""
    half = slice(len(env_steps) // 2, None)
    x, y = env_steps[half], hazard[half]
    slope, intercept = fit_power_law(x, y)
    factor = hazard_drop_to_bar(terminated)
    p_end = clip_fall_probability(math.exp(slope * math.log(x[-1]) + intercept), clip_steps)
    blocks = [np.arange(i, min(i + BLOCK_ITERATIONS, len(x))) for i in range(0, len(x), BLOCK_ITERATIONS)]
    rng = np.random.default_rng(seed)
    multiples = []
    for _ in range(draws):
        pick = np.concatenate([blocks[i] for i in rng.integers(len(blocks), size=len(blocks))])
        m = steps_multiple(fit_power_law(x[pick], y[pick])[0], factor)
        multiples.append(math.inf if m is None else m)
    multiple = steps_multiple(slope, factor)
    end_m = float(x[-1]) / 1e6

    def at(m: float | None) -> float | None:
        return None if m is None or m == math.inf else round(m * end_m, 1)

    lo, hi = (float(np.quantile(multiples, q, method="nearest")) for q in (0.05, 0.95))
    return {"fit_iterations": len(x), "slope_per_log_env_step": round(slope, 3),
            "p_train_at_end": round(p_end, 3), "terminated": terminated,
            "hazard_factor_to_bar": round(factor, 3), "env_steps_at_end_M": round(end_m, 2),
            "env_steps_to_bar_M": at(multiple), "env_steps_to_bar_M_90": [at(lo), at(hi)],
            "share_of_draws_declining": round(float(np.mean(np.isfinite(multiples))), 3),
            "_intercept": intercept}


def plot(rows: list[tuple[str, np.ndarray, np.ndarray, dict]], out: Path) -> None:
    """Each run's training hazard (25-iteration mean) against env steps, its fit on the last half
    extended to the bar's level, and that level (the fit's end value times the factor)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from contactmimic.atomic import replacing

    fig, ax = plt.subplots(figsize=(8, 5))
    for label, env_steps, hazard, fit in rows:
        kernel = np.ones(BLOCK_ITERATIONS) / BLOCK_ITERATIONS
        line, = ax.plot(env_steps[BLOCK_ITERATIONS - 1:] / 1e6, np.convolve(hazard, kernel, mode="valid"),
                        label=f"{label}: to the bar at {fit['env_steps_to_bar_M']} M", lw=1)
        half = env_steps[len(env_steps) // 2:]
        reach = fit["env_steps_to_bar_M"] or 10 * half[-1] / 1e6
        x = np.geomspace(half[0], max(reach * 1e6, half[-1]), 50)
        ax.plot(x / 1e6, np.exp(fit["_intercept"]) * x ** fit["slope_per_log_env_step"], "--", color=line.get_color())
        level = np.exp(fit["_intercept"]) * half[-1] ** fit["slope_per_log_env_step"] * fit["hazard_factor_to_bar"]
        ax.axhline(level, color=line.get_color(), lw=0.5, ls=":")
    ax.set(xscale="log", yscale="log", xlabel="env steps (M)", ylabel="training falls per control step",
           title="the training hazard's trend (dashed: fit on the last half; dotted: the bar's level)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    with replacing(out) as tmp:
        fig.savefig(tmp, dpi=90, format="png")


def run_projection(run_dir: Path, terminated: float) -> dict:
    from contactmimic.motion.library import library_clip
    from contactmimic.tasks.humanoid.config import DECIMATION, TIMESTEP

    config = json.loads((run_dir / "config.json").read_text())
    task = config["task"]
    if not task.startswith("motion-"):
        raise ValueError(f"{run_dir}: task {task!r} is not a G1 motion task (motion-<name>).")
    clip_steps = library_clip(task.removeprefix("motion-")).duration / (DECIMATION * TIMESTEP)
    steps_per_it = config["num_envs"] * config["train_cfg"]["num_steps_per_env"]
    end = dict(scalars(run_dir, "Episode_Termination/motion_end"))
    length = dict(scalars(run_dir, "Train/mean_episode_length"))
    its = np.asarray(sorted(set(end) & set(length)))
    if len(its) < 2 * BLOCK_ITERATIONS:
        raise ValueError(f"{run_dir}: {len(its)} logged iterations, need at least {2 * BLOCK_ITERATIONS}.")
    hazard = fall_hazard(np.asarray([end[i] for i in its]), np.asarray([length[i] for i in its]))
    env_steps = (its + 1.0) * steps_per_it
    out = {"run": str(run_dir), "task": task, "clip_control_steps": round(clip_steps),
           **project(env_steps, hazard, clip_steps, terminated), "_env_steps": env_steps, "_hazard": hazard}
    seconds = training_seconds(run_dir)
    if seconds:
        per_m = seconds[-1] / (len(seconds) * steps_per_it / 1e6)
        out["training_s_per_M_env_steps"] = round(per_m)
        if out["env_steps_to_bar_M"] is not None:
            out["training_hours_to_bar"] = round(out["env_steps_to_bar_M"] * per_m / 3600, 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="RUN=TERMINATED",
                        help="a training run directory (config.json, events) and the protocol's terminations of its "
                             "last checkpoint (mean of on and off, kicked start)")
    parser.add_argument("--plot", type=Path, help="also plot every run's hazard and trend into this PNG")
    args = parser.parse_args()
    rows = []
    for item in args.runs:
        run, _, terminated = item.rpartition("=")
        if not run:
            sys.exit(f"error: {item!r} is not RUN=TERMINATED (e.g. runs/x/train/contactmimic_s0=0.19).")
        if not (Path(run) / "config.json").is_file():
            sys.exit(f"error: {run} has no config.json; pass a training run directory (runs/.../train/NAME_sN).")
        try:
            value = float(terminated)
        except ValueError:
            sys.exit(f"error: {item!r}: the terminations after '=' must be a number in (0, 1).")
        try:
            out = run_projection(Path(run), value)
        except ValueError as exc:
            sys.exit(f"error: {exc}")
        rows.append((out["task"].removeprefix("motion-"), out.pop("_env_steps"), out.pop("_hazard"), out))
        print(json.dumps({k: v for k, v in out.items() if not k.startswith("_")}))
    if args.plot:
        plot(rows, args.plot)


if __name__ == "__main__":
    main()
