"""``scripts/dragmesh_units_table.py`` on the committed units: the door_left row (all five of its
seed-0 units are committed) as the methods README states it, PICA's and state-only's seed 0 beside
them from the study's results, and a missing folder as one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRIPT = str(REPO / "scripts/dragmesh_units_table.py")


def test_the_door_left_row_from_the_committed_units():
    out = subprocess.run(
        [
            sys.executable,
            SCRIPT,
            str(REPO / "docs/results/dragmesh_per_object/methods/units"),
            "--results",
            str(REPO / "docs/results/dragmesh_per_object/results.json.gz"),
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    row = next(line for line in out.splitlines() if line.startswith("| door_left "))
    assert row == (
        "| door_left | 1.00 / 0.95 / 1.00 (0.00) | 0.10 / 0.75 / 0.10 (0.90) | 0.35 / 0.20 / 0.35 (0.65) "
        "| 1.00 / 0.20 / 1.00 (0.00) | 0.00 / 0.00 / 0.00 (0.45) | 0.55 (0.45) | 1.00 (0.00) |"
    )
    assert row in (REPO / "docs/results/dragmesh_per_object/methods/README.md").read_text()
    missing = subprocess.run([sys.executable, SCRIPT, "nowhere"], capture_output=True, text=True)
    assert missing.returncode == 2
    assert missing.stderr.strip() == "dragmesh_units_table.py: no such file or folder: nowhere"
