"""Reproducing a seeded rollout on another machine: what decides its last digits (the CPU and the
numeric libraries), and how far they may move.

A seeded evaluation repeats exactly on one machine, but not across CPU families: onnxruntime and
MuJoCo pick their SIMD kernels per CPU at run time (AVX-512 or not, FMA or not), and a closed-loop
rollout carries a rounding difference on from step to step. A shipped policy's record therefore
keeps, beside its reference figures, the figures each fingerprinted machine measured, so that the
reproduction test can be exact where the machine is one seen before and within a stated rounding
bound elsewhere (``tests/test_shipped_policies.py``).

Written here rather than taken from a library: ``platform`` names neither the CPU model nor its
SIMD flags on Linux, and ``py-cpuinfo`` would be a dependency for one line of ``/proc/cpuinfo``.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512_vnni", "avx512_bf16", "amx_tile")
"""The CPU flags that select different floating-point kernels in onnxruntime, MuJoCo or NumPy."""

LIBRARIES = ("onnxruntime", "mujoco", "numpy", "torch")
"""The libraries whose versions change a rollout's arithmetic."""


def _cpuinfo(path: Path = Path("/proc/cpuinfo")) -> tuple[str, list[str]]:
    """The first processor's model name with its family/model numbers (a virtual machine may name only
    the vendor's line, "AMD EPYC"), and which of ``SIMD_FLAGS`` it has (the platform's name and [] off
    Linux)."""
    if not path.is_file():
        return platform.processor() or platform.machine(), []
    fields: dict[str, str] = {}
    for line in path.read_text().splitlines():
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    flags = set(fields.get("flags", "").split())
    model = f"{fields.get('model name', '')} (family {fields.get('cpu family', '?')}, model {fields.get('model', '?')})"
    return model, [f for f in SIMD_FLAGS if f in flags]


def numeric_fingerprint() -> dict:
    """This machine's fingerprint: architecture, CPU model, SIMD flags and library versions."""
    model, flags = _cpuinfo()
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"arch": platform.machine(), "cpu": model, "simd": flags, "libraries": versions}


def rounding_bound(metric: str) -> float:
    """How far a figure may move on a CPU of another family: 1 mm for errors in millimetres, 0.02 for
    fractions of steps, none for terminations (an episode either ends or not). Measured on 2026-12-22
    on an AMD EPYC without AVX-512 against records written elsewhere: 0.03 mm and 0.008 at most; the
    bounds stay far under what separates two checkpoints of one training (5-25 mm, 0.05-0.2)."""
    return 0.0 if metric == "terminated" else 1.0 if metric.endswith("_mm") else 0.02


def figures_for_this_machine(reproduce: dict) -> tuple[dict, bool]:
    """The figures a record's ``reproduce`` block expects here, and whether they are exact: the ones
    measured on a machine with this fingerprint if the record has them (``machines``), else the
    reference figures (``metrics``), to be met within ``rounding_bound``."""
    here = numeric_fingerprint()
    for entry in reproduce.get("machines", []):
        if entry["fingerprint"] == here:
            return entry["metrics"], True
    return reproduce["metrics"], False
