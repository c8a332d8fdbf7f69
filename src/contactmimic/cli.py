"""The ``contactmimic`` command: tyro subcommands over config dataclasses.

    contactmimic list                         task ids, one per line, then the description
    contactmimic bench sim TASK [--num-envs 64 --num-threads 2 --json]
"""

from __future__ import annotations

import json
import logging
import sys
from dataclasses import dataclass

import tyro

from contactmimic.errors import ConfigError


@dataclass(frozen=True)
class ListTasks:
    """List the registered task ids."""


@dataclass(frozen=True)
class BenchSim:
    """Env steps/s of TASK against raw MuJoCo stepping of the same model, in one run."""

    task: tyro.conf.Positional[str]
    """Task id (see `contactmimic list`)."""
    num_envs: int = 64
    """Parallel worlds."""
    num_threads: int = 2
    """Threads stepping the worlds (for both the env and the raw baseline)."""
    steps: int = 300
    """Control steps per round."""
    rounds: int = 5
    """Interleaved measurement rounds; medians are reported."""
    mechanisms: bool = True
    """Also measure mujoco.rollout and a Python thread pool as stepping mechanisms."""
    json: bool = False
    """Print one JSON object (else a short summary)."""


COMMANDS: dict[tuple[str, ...], type] = {("list",): ListTasks, ("bench", "sim"): BenchSim}
"""Subcommand words -> the dataclass tyro parses the rest of the command line into."""


def _parse(argv: list[str]) -> ListTasks | BenchSim:
    """Pick the subcommand by its leading words, then let tyro parse its dataclass."""
    for words, cls in COMMANDS.items():
        if tuple(argv[: len(words)]) == words:
            return tyro.cli(cls, args=argv[len(words):], prog="contactmimic " + " ".join(words))
    shown = ", ".join(" ".join(w) for w in COMMANDS)
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0)
    got = " ".join(argv[:2]) if argv else "(nothing)"
    print(f"contactmimic: error: unknown command {got!r}. Commands: {shown}.", file=sys.stderr)
    raise SystemExit(2)


def _run(cmd: ListTasks | BenchSim) -> int:
    from contactmimic import registry

    if isinstance(cmd, ListTasks):
        for task_id in registry.task_ids():
            print(f"{task_id}\t{registry.get_task(task_id).description}")
        return 0
    bench = cmd
    if bench.num_envs < 1 or bench.num_threads < 1 or bench.steps < 1 or bench.rounds < 1:
        raise ConfigError("bench sim: --num-envs, --num-threads, --steps and --rounds must all be >= 1.")
    registry.get_task(bench.task)  # fail fast on a bad task id
    from contactmimic.bench.sim import bench_sim

    result = bench_sim(task=bench.task, num_envs=bench.num_envs, num_threads=bench.num_threads,
                       steps=bench.steps, rounds=bench.rounds, mechanisms=bench.mechanisms)
    if bench.json:
        print(json.dumps(result))
    else:
        print(f"{bench.task}: env {result['env_steps_per_s']:.0f} steps/s, raw {result['raw_steps_per_s']:.0f} "
              f"steps/s, ratio {result['ratio']:.3f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    cmd = _parse(sys.argv[1:] if argv is None else list(argv))
    try:
        return _run(cmd)
    except ConfigError as err:
        print(f"contactmimic: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
