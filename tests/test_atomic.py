"""Atomic writes: a failed write leaves the saved file as it was and no temporary file behind."""

import json

import numpy as np
import pytest

from contactmimic.atomic import replacing, write_json


def test_successful_write_replaces_the_file_readable_by_all(tmp_path):
    path = write_json({"a": 1}, tmp_path / "sub" / "x.json")
    write_json({"a": 2}, path)
    assert json.loads(path.read_text()) == {"a": 2}
    assert path.stat().st_mode & 0o777 == 0o644
    assert sorted(p.name for p in path.parent.iterdir()) == ["x.json"]


def test_failed_write_keeps_what_was_saved(tmp_path):
    path = write_json({"a": 1}, tmp_path / "x.json")
    with pytest.raises(TypeError):
        write_json({"a": object()}, path)  # not JSON-serializable, half the file written
    assert json.loads(path.read_text()) == {"a": 1}
    with pytest.raises(RuntimeError), replacing(tmp_path / "y.npz") as tmp, open(tmp, "wb") as f:
        np.savez(f, v=np.arange(3))
        raise RuntimeError("interrupted")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json"]
