"""Atomic file writes: a temporary file in the target's directory, then a rename, so a crash never
leaves a half-written file where a reader expects a whole one."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def write_json(data, path: str | Path, *, indent: int = 1) -> Path:
    """Write ``data`` as JSON to ``path`` atomically (readable by all: mode 644); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".json.tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=indent)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
