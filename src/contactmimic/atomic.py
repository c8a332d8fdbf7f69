"""Atomic file writes: a temporary file in the target's directory, then a rename, so a crash never
leaves a half-written file where a reader expects a whole one, and a failed write never replaces
what was already saved.

Every writer of the package (checkpoints, clips, demos, datasets, videos, ONNX files, reports) goes
through ``replacing``; a library that only writes to a path of its own choosing (``torch.save``,
``np.savez``, ``pq.write_table``, PyAV, ``onnx.save``) is handed the temporary path.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def replacing(path: str | Path) -> Iterator[str]:
    """Yield a temporary path beside ``path``; when the block ends without an error it is renamed onto
    ``path`` (mode 644, readable by all); on an error it is removed and ``path`` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=path.suffix + ".tmp")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(data, path: str | Path, *, indent: int = 1, default=None) -> Path:
    """Write ``data`` as JSON to ``path`` atomically; returns the path."""
    path = Path(path)
    with replacing(path) as tmp, open(tmp, "w") as f:
        json.dump(data, f, indent=indent, default=default)
    return path
