"""The damping calibration of the DragMesh-2 task: one row of the two-sided criterion.

The nominal damping (``assets.articulated.objects``) is 10 x S for the smallest power of two S at
which (a) the open-loop demo replay succeeds on >= 90 % of the seven objects at x1 and <= 50 % at
x4, and (b) the adaptive scripted controller succeeds on >= 6 of 7 at x4. ``calibration_row(S)``
measures one S: one deterministic episode per object and cell, from the reference grasp.
"""

from __future__ import annotations

from contactmimic.assets.articulated.library import resolve_object
from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS, NOMINAL_DAMPING
from contactmimic.baselines import AdaptiveOpener, TrajectoryTracking
from contactmimic.eval.articulated import make_eval_env, run_episodes
from contactmimic.tasks.articulated.demo import grasp_and_demo

REFERENCE_DAMPING = 10.0
CELLS = (("replay", 1.0), ("replay", 4.0), ("adaptive", 4.0))


def calibration_row(multiplier: float, *, objects=tuple(DEFAULT_OBJECTS), cells=CELLS) -> dict[str, dict[str, bool]]:
    """``{"<controller>_x<shift>": {object: success_demo}}`` with the part's damping at
    REFERENCE_DAMPING x ``multiplier`` x shift (one deterministic episode each)."""
    row: dict[str, dict[str, bool]] = {f"{c}_x{m:g}": {} for c, m in cells}
    for name in objects:
        key, spec, info = resolve_object(name)
        grasp, demo = grasp_and_demo(key, lambda spec=spec, info=info: (spec, info))
        for shift in sorted({m for _, m in cells}):
            env = make_eval_env(
                name,
                REFERENCE_DAMPING * multiplier * shift / NOMINAL_DAMPING,
                episodes=1,
                num_threads=1,
                grasp_noise=0.0,
            )
            for controller, m in cells:
                if m != shift:
                    continue
                policy = (
                    TrajectoryTracking(env, demo)
                    if controller == "replay"
                    else AdaptiveOpener(env, grasp, info.handle_site, info.joint, info.demo_opening)
                )
                row[f"{controller}_x{m:g}"][name] = run_episodes(env, policy, stochastic=False, seed=0)[0].success_demo
            env.close()
    return row


def passes(row: dict[str, dict[str, bool]]) -> bool:
    """Both sides of the criterion on a row with the three ``CELLS``."""
    rate = {k: sum(v.values()) / len(v) for k, v in row.items()}
    return rate["replay_x1"] >= 0.9 and rate["replay_x4"] <= 0.5 and sum(row["adaptive_x4"].values()) >= 6
