"""``scripts/mpjpe_by_body.py``: on a shipped policy the per-body errors average to the headline
root-relative MPJPE (the same terms, regrouped), the pelvis's own entry is 0; the committed table
reprints from its JSON files; bad input is one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.script_module import load_script

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts/mpjpe_by_body.py"


def test_the_per_body_errors_regroup_the_headline_figure():
    from contactmimic.policies import shipped_policies

    result = load_script("mpjpe_by_body").by_body(
        str(shipped_policies()["wipe_whiteboard"]), condition="original-on", episodes=2, start="still", num_threads=1
    )
    by_body = result["by_body_mm"]
    assert len(by_body) == 14 and by_body["pelvis"] == 0.0
    assert np.mean(list(by_body.values())) == pytest.approx(result["mpjpe_root_mm"], rel=1e-6)
    assert 0.0 <= result["pelvis_yaw_offset_deg"] <= 180.0


def test_the_committed_table_reprints_and_bad_input_is_one_line(tmp_path):
    folder = REPO / "docs/results/error_by_body"
    out = subprocess.run([sys.executable, str(SCRIPT), "--table", str(folder)], capture_output=True, text=True)
    row = next(line for line in out.stdout.splitlines() if line.startswith("| shipped_wipe_whiteboard "))
    assert row in (folder / "README.md").read_text()
    for args, message in (
        ([str(tmp_path / "none.onnx")], f"no policy file {tmp_path / 'none.onnx'}; give a checkpoint"),
        (["wipe_whiteboard", "--start", "fast"], "unknown start 'fast'; valid: ['kicked', 'still']"),
        (["--table", str(tmp_path / "nowhere")], f"no such folder: {tmp_path / 'nowhere'}"),
    ):
        bad = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)
        assert bad.returncode == 2, bad.stderr
        assert bad.stderr.strip().startswith(f"mpjpe_by_body.py: {message}"), bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1
