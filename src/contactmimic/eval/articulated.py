"""The DragMesh-2 evaluation protocol: methods x objects x damping x mode, N episodes each.

Every episode starts from the reference grasp, each wrist joint offset by U(-2, 2) mm or mrad
(``GRASP_NOISE``, so episodes differ), with the part's damping fixed at x1, x2 or x4 of nominal,
and runs until success by the stricter of the two definitions, detachment, or the 300-step limit
(as in training, where success ends the episode; ending at the stricter threshold lets both
definitions be observed). Per episode we record success by both definitions (the part passed half
the demo's opening / half its joint range at any step), whether it ended by detachment before
reaching success (a detachment failure), the final opening fraction (q / demo opening), the mean
contact force between the hand and the handle, the action saturation (fraction of action components
with |a| > 0.99, "clip0.99") and the length. Results are grouped by training seed and summarized
with hierarchical bootstrap CIs (``stats.py``).

A method is a policy ``policy(env, obs, stochastic) -> actions``: a trained checkpoint (one per
seed) or a baseline (deterministic; its "seeds" are evaluation seeds).
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from contactmimic.assets.articulated.library import resolve_object
from contactmimic.assets.articulated.objects import ObjectInfo
from contactmimic.atomic import write_json
from contactmimic.envs.env import ContactEnv
from contactmimic.envs.mixed import with_sim
from contactmimic.errors import ConfigError
from contactmimic.eval.stats import bootstrap_mean
from contactmimic.sim import names as sensor_names
from contactmimic.tasks.articulated import articulated_env_cfg, with_fixed_damping
from contactmimic.tasks.articulated.config import GRASP_NOISE, success_threshold
from contactmimic.tasks.articulated.scene import OBJECT_PREFIX, TIMESTEP

RESULTS_FORMAT = "contactmimic-dragmesh-eval/1"
DAMPING_LEVELS = (1.0, 2.0, 4.0)
MODES = ("deterministic", "stochastic")
METRICS = ("success_demo", "success_range", "detached", "final_opening", "handle_force", "saturation", "length")

Policy = Callable[[ContactEnv, object, bool], torch.Tensor]


@dataclass(frozen=True)
class Episode:
    success_demo: bool
    success_range: bool
    detached: bool
    final_opening: float
    handle_force: float
    saturation: float
    length: int


def run_episodes(env: ContactEnv, policy: Policy, *, stochastic: bool, seed: int) -> list[Episode]:
    """One episode in every world of ``env`` (fresh, from the reference grasp); their outcomes."""
    with torch.inference_mode():  # env tensors made in inference mode can only be updated in it
        return _run_episodes(env, policy, stochastic=stochastic, seed=seed)


def _run_episodes(env: ContactEnv, policy: Policy, *, stochastic: bool, seed: int) -> list[Episode]:
    torch.manual_seed(seed)
    env.generator.manual_seed(seed)
    obs = env.reset()
    info = env.object_info
    joint_cols = env.sensors.columns([sensor_names.jointpos(f"{OBJECT_PREFIX}{info.joint}")])
    demo_q, range_q = success_threshold(info, "demo"), success_threshold(info, "range")
    strict_q = env.strict_success_q
    handle = env.contact_sensor.spec.part_index("handle")
    n = env.num_envs
    alive = torch.ones(n, dtype=torch.bool)
    best_q = torch.full((n,), -np.inf)
    final_q = torch.zeros(n)
    force_sum, saturated, steps = torch.zeros(n), torch.zeros(n), torch.zeros(n)
    detached = torch.zeros(n, dtype=torch.bool)
    while alive.any():
        actions = policy(env, obs, stochastic)
        saturated += torch.where(alive, (actions.abs() > 0.99).float().mean(dim=1), 0.0)
        obs, _, dones, _ = env.step(actions)
        steps += alive.float()
        ended = dones & alive
        # a detachment is a failure only before the part reached success (training episodes end at
        # success, so a policy may let go afterwards; that is not a failure to open)
        detached |= ended & env.termination_manager.value("detached") & (best_q < demo_q)
        # a world that ended was reset inside step(): its state now is the next episode's, so
        # its last measured opening and force are those of the step before
        live = alive & ~ended
        q = env.sensordata[:, joint_cols[0]]
        best_q = torch.where(live, torch.maximum(best_q, q), best_q)
        final_q = torch.where(live, q, final_q)
        succeeded = ended & env.termination_manager.value("success")  # passed the stricter threshold
        best_q = torch.where(succeeded, torch.clamp(best_q, min=strict_q), best_q)
        final_q = torch.where(succeeded, torch.clamp(final_q, min=strict_q), final_q)
        force_sum += torch.where(live, env.contact.forces[:, :, handle].sum(dim=1), 0.0)
        alive &= ~dones
    out = []
    for i in range(n):
        length = int(steps[i])
        out.append(
            Episode(
                success_demo=bool(best_q[i] >= demo_q),
                success_range=bool(best_q[i] >= range_q),
                detached=bool(detached[i]),
                final_opening=float(final_q[i] / info.demo_opening),
                handle_force=float(force_sum[i] / max(length - 1, 1)),  # steps measured
                saturation=float(saturated[i] / max(length, 1)),
                length=length,
            )
        )
    return out


class EmaPolicy:
    """A policy whose actions are smoothed at play: a_t = alpha x policy_t + (1 - alpha) a_(t-1),
    restarting from the policy's own action in each new episode (the reference's EMA at play)."""

    def __init__(self, policy: Policy, alpha: float) -> None:
        if not 0 < alpha <= 1:
            raise ConfigError(f"EMA alpha must be in (0, 1], got {alpha}.")
        self._policy, self._alpha = policy, alpha
        self._last: torch.Tensor | None = None

    def __call__(self, env: ContactEnv, obs, stochastic: bool = False) -> torch.Tensor:
        action = self._policy(env, obs, stochastic)
        fresh = (env.episode_length_buf == 0).unsqueeze(1)
        if self._last is None or self._last.shape != action.shape:
            self._last = action
        self._last = torch.where(fresh, action, self._alpha * action + (1 - self._alpha) * self._last)
        return self._last


class EvalEnv(ContactEnv):
    """The opening task of one object for evaluation: damping fixed, one episode per world, ending
    at success by the stricter of the two definitions, so an evaluation episode ends as a training
    episode does and both definitions are observed."""

    def __init__(
        self,
        object_name: str,
        damping: float,
        episodes: int,
        num_threads: int | None = None,
        grasp_noise: float = GRASP_NOISE,
    ) -> None:
        self.object_info: ObjectInfo = resolve_object(object_name)[2]
        """The object's facts (joint, range, handle, demo opening)."""
        strict = max(("demo", "range"), key=lambda d: success_threshold(self.object_info, d))
        self.strict_success_q = success_threshold(self.object_info, strict)
        """The part's joint value at which an episode ends as a success."""
        cfg = with_sim(
            articulated_env_cfg(object=object_name, success=strict, grasp_noise=grasp_noise),
            num_envs=episodes,
            num_threads=num_threads,
        )
        super().__init__(with_fixed_damping(cfg, damping))


def make_eval_env(
    object_name: str, damping: float, episodes: int, num_threads: int | None = None, grasp_noise: float = GRASP_NOISE
) -> EvalEnv:
    """``EvalEnv`` of ``object_name`` at ``damping`` x nominal, ``episodes`` worlds, each starting
    ``grasp_noise`` (uniform, per wrist joint) off the reference grasp."""
    return EvalEnv(object_name, damping, episodes, num_threads, grasp_noise)


def summarize_episodes(by_seed: list[list[Episode]], *, seed: int = 0) -> dict:
    """Bootstrap estimates of every metric over seeds and episodes."""
    return {
        m: bootstrap_mean([[float(getattr(e, m)) for e in eps] for eps in by_seed], seed=seed).as_dict()
        for m in METRICS
    }


def summarize(results: list[dict]) -> dict:
    """The top-level summary: per method, mode and damping, success by both definitions averaged
    over objects (objects weighted equally), with CIs; and per method and mode the worst case over
    the damping levels."""
    summary: dict = {}
    methods = sorted({r["method"] for r in results})
    for method in methods:
        summary[method] = {}
        for mode in MODES:
            rows = [r for r in results if r["method"] == method and r["mode"] == mode]
            if not rows:
                continue
            per_damping = {}
            for damping in sorted({r["damping"] for r in rows}):
                cell = [r for r in rows if r["damping"] == damping]
                entry = {}
                for metric in ("success_demo", "success_range", "detached", "saturation"):
                    # pool episodes per seed across objects, so each seed's group spans every object
                    seeds = sorted({s for r in cell for s in r["episodes_by_seed"]})
                    groups = [[e[metric] for r in cell for e in r["episodes_by_seed"].get(s, [])] for s in seeds]
                    entry[metric] = bootstrap_mean(groups).as_dict()
                per_damping[str(damping)] = entry
            worst = min(per_damping.values(), key=lambda e: e["success_demo"]["mean"])
            summary[method][mode] = {
                "by_damping": per_damping,
                "worst_case_success_demo": worst["success_demo"]["mean"],
            }
    return summary


def evaluate(
    methods: dict[str, Callable[[ContactEnv, str, int], Policy]],
    seeds: dict[str, list[int]],
    objects: list[str],
    *,
    episodes: int = 20,
    damping_levels=DAMPING_LEVELS,
    modes=MODES,
    num_threads: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run the protocol. ``methods[name](env, object, seed)`` builds the policy of one training seed;
    ``seeds[name]`` lists them. Returns the versioned results dict (see ``save_results``)."""
    results = []
    for obj in objects:
        for damping in damping_levels:
            env = make_eval_env(obj, damping, episodes, num_threads)
            for name, factory in methods.items():
                for mode in modes:
                    by_seed = {}
                    for seed in seeds[name]:
                        policy = factory(env, obj, seed)
                        eps = run_episodes(env, policy, stochastic=mode == "stochastic", seed=1000 + seed)
                        by_seed[str(seed)] = [asdict(e) for e in eps]
                    groups = [[Episode(**e) for e in v] for v in by_seed.values()]
                    results.append(
                        {
                            "method": name,
                            "object": obj,
                            "damping": damping,
                            "mode": mode,
                            "metrics": summarize_episodes(groups),
                            "episodes_by_seed": by_seed,
                        }
                    )
                    if progress:
                        progress(f"eval {name} {obj} x{damping:g} {mode}")
            env.close()
    return results_header(
        episodes=episodes, damping_levels=damping_levels, modes=modes, seeds=seeds, objects=objects
    ) | {"summary": summarize(results), "results": results}


def results_header(*, episodes: int, damping_levels, modes, seeds: dict, objects: list[str]) -> dict:
    """The provenance fields of a results file."""
    return {
        "format": RESULTS_FORMAT,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "mujoco_version": mujoco.__version__,
        "torch_version": torch.__version__,
        "backend": "cpu",
        "solver": {"timestep": TIMESTEP, "integrator": "implicitfast", "cone": "elliptic", "impratio": 10.0},
        "success_definitions": {
            "demo": "part passes 50 % of the demo's scripted opening",
            "range": "part passes 50 % of its joint range",
        },
        "episodes": episodes,
        "damping_levels": list(damping_levels),
        "modes": list(modes),
        "seeds": seeds,
        "objects": list(objects),
    }


def save_results(results: dict, path: str | Path) -> Path:
    return write_json(results, path)


def load_results(path: str | Path) -> dict:
    """A results JSON written by ``save_results``, plain or gzipped (``.json.gz``, how the full run's
    5 MB of per-episode outcomes are kept in the repository)."""
    import gzip

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"results file {path} does not exist.")
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    data = json.loads(text)
    if data.get("format") != RESULTS_FORMAT:
        raise ConfigError(f"{path} is not a {RESULTS_FORMAT} file (format {data.get('format')!r}).")
    return data
