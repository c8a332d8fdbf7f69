"""Learning curves of the DragMesh-2 policies: the deterministic outcome of every saved checkpoint.

The benchmark's table says how well the final policies do; it cannot say whether training made
them so. Evaluation episodes start from the one reference grasp with no noise, so a deterministic
episode of one checkpoint is one number: this module runs each checkpoint of each training once per
object (damping fixed, nominal by default) and records its outcome. From that, ``summarize_curve``
gives success by iteration per method and how often the final outcome was already the outcome of
the first checkpoint, which separates "training learned to open" from "the initialization opened
(or not) and training kept it".

All checkpoints of one object run together, one world each, in one env: MuJoCo steps worlds
independently, so a world's episode is the one it would have alone (a test checks this against
``eval.articulated.run_episodes`` of each checkpoint on its own).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from contactmimic.errors import ConfigError
from contactmimic.eval.articulated import make_eval_env, run_episodes


def checkpoint_iterations(run_dir: str | Path) -> list[int]:
    """Iterations of the ``model_<it>.pt`` checkpoints in ``run_dir``, ascending."""
    its = sorted(int(p.stem.split("_")[1]) for p in Path(run_dir).glob("model_*.pt"))
    if not its:
        raise ConfigError(f"{run_dir} holds no model_*.pt checkpoint.")
    return its


def learning_curve(
    object_name: str, runs: dict[tuple[str, int], Path], *, damping: float = 1.0, num_threads: int | None = 1
) -> list[dict]:
    """One deterministic episode per checkpoint of every run in ``runs`` ((method, seed) -> run dir)
    on ``object_name`` at ``damping``: rows of method, seed, iteration and the episode's outcome."""
    from contactmimic.rl.runner import actor_from_checkpoint

    units = [
        (method, seed, it, Path(run_dir) / f"model_{it}.pt")
        for (method, seed), run_dir in sorted(runs.items())
        for it in checkpoint_iterations(run_dir)
    ]
    # every world from the exact reference grasp (no reset noise), so one episode is the checkpoint's outcome
    env = make_eval_env(object_name, damping, len(units), num_threads=num_threads, grasp_noise=0.0)
    try:
        actors = [actor_from_checkpoint(path, env) for *_, path in units]

        def policy(env, obs, stochastic):
            return torch.cat([actor(obs[i : i + 1], stochastic_output=False) for i, actor in enumerate(actors)])

        episodes = run_episodes(env, policy, stochastic=False, seed=0)
    finally:
        env.close()
    return [
        {
            "method": method,
            "seed": seed,
            "iteration": it,
            "object": object_name,
            "damping": damping,
            "success_demo": ep.success_demo,
            "detached": ep.detached,
            "final_opening": ep.final_opening,
            "handle_force": ep.handle_force,
            "length": ep.length,
        }
        for (method, seed, it, _), ep in zip(units, episodes, strict=True)
    ]


def summarize_curve(rows: Sequence[dict]) -> dict:
    """Per method: success (demo definition) by iteration, averaged over seeds and objects, and
    ``decided_at_start``: the fraction of (seed, object) pairs whose last checkpoint's outcome equals
    the first's (1.0: training never changed a success into a failure or back)."""
    out: dict[str, dict] = {}
    for method in sorted({r["method"] for r in rows}):
        mine = [r for r in rows if r["method"] == method]
        its = sorted({r["iteration"] for r in mine})
        by_it = {str(it): float(np.mean([r["success_demo"] for r in mine if r["iteration"] == it])) for it in its}
        pairs: dict[tuple[int, str], list[dict]] = {}
        for r in mine:
            pairs.setdefault((r["seed"], r["object"]), []).append(r)
        same, learned, lost = 0, 0, 0
        for runs in pairs.values():
            runs.sort(key=lambda r: r["iteration"])
            first, last = runs[0]["success_demo"], runs[-1]["success_demo"]
            same += first == last
            learned += (not first) and last
            lost += first and not last
        out[method] = {
            "success_by_iteration": by_it,
            "decided_at_start": same / len(pairs),
            "learned": learned / len(pairs),
            "lost": lost / len(pairs),
            "pairs": len(pairs),
        }
    return out
