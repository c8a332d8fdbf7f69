"""Policies that ship with the package: ONNX files with their metadata (``runs.export``), each with a
JSON record beside it of the command and config that trained it, so ``play``, ``deploy`` and the
evaluation run them with no training. ``contactmimic policies`` lists them.

A shipped policy is named by its file's stem: ``wipe_whiteboard`` (the G1, CONTACTMimic on the
wipe), ``pica-<object>`` (the hand, PICA on one demo object)."""

from __future__ import annotations

import json
from pathlib import Path

from contactmimic.errors import ConfigError

SHIPPED_DIR = Path(__file__).parent
"""Where the shipped ``NAME.onnx`` and ``NAME.json`` files live."""


def shipped_policies() -> dict[str, Path]:
    """Name -> ONNX path of every shipped policy."""
    return {p.stem: p for p in sorted(SHIPPED_DIR.glob("*.onnx"))}


def shipped_record(name: str) -> dict:
    """The JSON record beside a shipped policy (how it was trained and what it scored)."""
    path = SHIPPED_DIR / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def resolve_policy(source: str) -> Path:
    """The policy file of ``source``: a checkpoint (``.pt``), an ONNX file, or a shipped policy's name.
    One clear error when it is none of these."""
    path = Path(source)
    if path.suffix in (".pt", ".onnx"):
        if not path.is_file():
            raise ConfigError(
                f"no policy file {path}; give a checkpoint (.pt), an exported .onnx or a shipped "
                f"policy name: {sorted(shipped_policies())}."
            )
        return path
    shipped = shipped_policies()
    if source not in shipped:
        raise ConfigError(
            f"unknown policy {source!r}: not a .pt or .onnx file, nor a shipped policy; shipped: {sorted(shipped)}."
        )
    return shipped[source]
