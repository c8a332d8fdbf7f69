"""Multi-GPU training: one process per GPU under ``torchrun``, through rsl_rl's distributed PPO.

rsl_rl reads ``WORLD_SIZE``, ``RANK`` and ``LOCAL_RANK`` (set by torchrun), joins an NCCL process
group, averages gradients across ranks and writes logs and checkpoints on rank 0 only. What is ours:

- ``contactmimic train TASK --gpus N`` on one node re-runs itself as
  ``python -m torch.distributed.run --standalone --nproc_per_node N -m contactmimic.cli train TASK ...``
  (checking first that N CUDA devices exist);
- each rank simulates its own worlds on its own GPU (the warp backend on ``cuda:LOCAL_RANK``), with
  its seed offset by its global rank so the ranks do not collect the same experience;
- only rank 0 writes the run directory's config and git state (rsl_rl gates its own writes).

Several nodes: start the same command on every node with torchrun's rendezvous options instead of
``--gpus`` (see docs/scale.md); the code reads only the environment torchrun sets.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from contactmimic.errors import ConfigError


@dataclass(frozen=True)
class Rank:
    """This process's place in a distributed run (world_size 1: not distributed)."""

    world_size: int = 1
    rank: int = 0
    local_rank: int = 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def writes(self) -> bool:
        """Whether this process writes the run directory (rank 0 only)."""
        return self.rank == 0

    @property
    def device(self) -> str:
        """The CUDA device of this rank (rsl_rl requires cuda:LOCAL_RANK)."""
        return f"cuda:{self.local_rank}"

    def seed(self, base: int) -> int:
        return base + self.rank


def current_rank(environ: dict | None = None) -> Rank:
    """The rank torchrun gave this process, from its environment variables."""
    env = os.environ if environ is None else environ
    try:
        rank = Rank(int(env.get("WORLD_SIZE", "1")), int(env.get("RANK", "0")), int(env.get("LOCAL_RANK", "0")))
    except ValueError as err:
        raise ConfigError(f"WORLD_SIZE, RANK and LOCAL_RANK must be integers: {err}") from err
    if not (0 <= rank.rank < rank.world_size and 0 <= rank.local_rank < rank.world_size):
        raise ConfigError(f"inconsistent torchrun environment: {rank}.")
    return rank


def torchrun_command(argv: list[str], gpus: int) -> list[str]:
    """The command that runs ``contactmimic <argv>`` as ``gpus`` processes on this node."""
    return [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        f"--nproc_per_node={gpus}",
        "-m",
        "contactmimic.cli",
        *argv,
    ]


def check_gpus(gpus: int) -> None:
    """A clear error unless ``gpus`` CUDA devices are visible."""
    import torch

    found = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if found < gpus:
        raise ConfigError(
            f"--gpus {gpus} needs {gpus} CUDA devices; torch sees {found} "
            f"(torch {torch.__version__}). Train on the CPU backend without --gpus, or on a GPU machine."
        )


def launch(argv: list[str], gpus: int) -> int:
    """Re-run ``contactmimic <argv>`` under torchrun with ``gpus`` processes; returns its exit code."""
    import subprocess

    check_gpus(gpus)
    return subprocess.call(torchrun_command(argv, gpus))
