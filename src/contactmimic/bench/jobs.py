"""Run a benchmark's independent jobs: in local processes, or on a Ray cluster.

A job is a module-level function and its arguments; it writes its output atomically to a fixed
place under the benchmark's ``out`` directory and returns a short label. The benchmark then reads
every job's output back and writes one results JSON and one report, whichever way the jobs ran.

- ``executor="local"`` (the default): a ``ProcessPoolExecutor`` of ``workers`` spawned processes; with
  one worker the jobs run in this process, one after another, since a lone worker process would add
  only its start-up (the imports and the authored clips, 5-20 s a pool) and run nothing beside it.
- ``executor="ray"``: one Ray task per job (``num_cpus`` each; ``num_gpus`` when the jobs train
  on GPUs), on the cluster at ``ray_address`` (``"auto"`` joins the one this machine belongs to;
  None starts a local Ray instance). Ray is the optional extra ``[ray]``. Jobs read and write
  ``out``, so on a multi-node cluster it must be a path every node sees (a shared filesystem).

A local worker ends with its parent: killed (a ``kill`` or a closed terminal), the benchmark leaves
no orphaned worker to train on into the folder that its rerun then resumes (two writers of one run).
Ray's own scheduler places the tasks, retries none (a failed job fails the run, as it does locally)
and a rerun skips the jobs whose outputs exist, exactly as a local rerun does.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from contactmimic.errors import ConfigError, check

log = logging.getLogger(__name__)
EXECUTORS = ("local", "ray")


def check_executor(executor: str) -> None:
    """A ConfigError naming the valid executors unless ``executor`` is one."""
    check(executor in EXECUTORS, f"jobs executor must be one of {', '.join(map(repr, EXECUTORS))}, got {executor!r}.")


@dataclass(frozen=True)
class JobsCfg:
    """Where a benchmark's jobs run."""

    executor: str = "local"
    """'local' (processes on this machine) or 'ray' (tasks on a Ray cluster; the ``[ray]`` extra)."""
    workers: int = 1
    """Local executor: jobs at a time (1: in this process)."""
    ray_address: str | None = None
    """Ray executor: cluster address ('auto', 'ray://host:10001'); None starts a local instance."""
    num_cpus: float = 1.0
    """Ray executor: CPUs each job reserves."""
    num_gpus: float = 0.0
    """Ray executor: GPUs each job reserves (training on the warp backend)."""

    def __post_init__(self) -> None:
        check_executor(self.executor)
        check(self.workers >= 1, f"workers must be >= 1, got {self.workers}.")
        check(self.num_cpus > 0 and self.num_gpus >= 0, "num_cpus must be > 0 and num_gpus >= 0.")


Job = tuple  # (function, *args)


def run_jobs(jobs: list[Job], cfg: JobsCfg, label: str) -> list[str]:
    """Run ``jobs`` (each ``(fn, *args)``); returns their labels in completion order. A job that
    raises stops the run with its error once the jobs already running have finished or been cancelled."""
    if not jobs:
        return []
    if cfg.executor == "ray":
        return _run_ray(jobs, cfg, label)
    if cfg.workers == 1:
        return _run_inline(jobs, label)
    return _run_local(jobs, cfg.workers, label)


def _run_inline(jobs: list[Job], label: str) -> list[str]:
    from tqdm import tqdm

    done = []
    with tqdm(total=len(jobs), desc=label, unit="job") as bar:
        for fn, *args in jobs:
            done.append(fn(*args))
            bar.set_postfix_str(done[-1])
            bar.update()
    return done


PARENT_POLL_S = 1.0
"""How often (s) a local worker checks that the process that started it is still there."""


def exit_with_parent(parent_pid: int) -> None:
    """A pool worker's initializer: a daemon thread ends the worker (``os._exit``) once its parent
    is gone. ``ProcessPoolExecutor`` only notices a dead parent between jobs, and a job here is an
    hour's training. Written here rather than with ``prctl(PR_SET_PDEATHSIG)``: that is Linux-only
    and fires on the death of the parent *thread*; polling the parent pid is portable and enough at
    a one-second grain."""

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _run_local(jobs: list[Job], workers: int, label: str) -> list[str]:
    from tqdm import tqdm

    done = []
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=exit_with_parent, initargs=(os.getpid(),)
    ) as pool:
        futures = [pool.submit(fn, *args) for fn, *args in jobs]
        try:
            with tqdm(total=len(futures), desc=label, unit="job") as bar:
                for future in cf.as_completed(futures):
                    done.append(future.result())
                    bar.set_postfix_str(done[-1])
                    bar.update()
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return done


def import_ray():
    """The ``ray`` module, or a ConfigError saying how to install it."""
    try:
        import ray
    except ImportError as err:
        raise ConfigError(
            f"the ray executor needs Ray, which is not installed ({err}); install the extra: "
            "pip install 'contactmimic[ray]', or use executor='local'."
        ) from err
    return ray


def _run_ray(jobs: list[Job], cfg: JobsCfg, label: str) -> list[str]:
    from tqdm import tqdm

    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        log.info("connecting to Ray at %s", cfg.ray_address or "a new local instance")
        ray.init(address=cfg.ray_address, include_dashboard=False, log_to_driver=True, logging_level=logging.WARNING)
    cache: dict[Callable, object] = {}
    pending = []
    for fn, *args in jobs:
        if fn not in cache:
            cache[fn] = ray.remote(num_cpus=cfg.num_cpus, num_gpus=cfg.num_gpus, max_retries=0)(fn)
        pending.append(cache[fn].remote(*args))
    done = []
    try:
        with tqdm(total=len(pending), desc=f"{label} (ray)", unit="job") as bar:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                done.append(ray.get(ready[0]))
                bar.set_postfix_str(done[-1])
                bar.update()
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()
    return done
