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


def test_the_seed_0_summary_row_is_the_count_over_the_seven_objects():
    """gla_no_pica's seed-0 row: its best-checkpoint x4 mean is the count of successes over the seven
    committed units' 140 deterministic episodes (counted here by hand from the files), its CI holds
    the mean, and the row is the one the methods README shows."""
    import gzip
    import json

    units = REPO / "docs/results/dragmesh_per_object/methods/units"
    out = subprocess.run(
        [sys.executable, SCRIPT, str(units), "--summary"], capture_output=True, text=True, check=True
    ).stdout
    row = next(line for line in out.splitlines() if line.startswith("| gla_no_pica "))
    successes, episodes = 0, 0
    for path in sorted(units.glob("*/gla_no_pica_s0.json.gz")):
        for r in json.loads(gzip.decompress(path.read_bytes()))["results"]:
            if (r["method"], r["damping"], r["mode"]) == ("gla_no_pica", 4.0, "deterministic"):
                successes += sum(e["success_demo"] for e in r["episodes_by_seed"]["0"])
                episodes += len(r["episodes_by_seed"]["0"])
    assert episodes == 140
    cells = [c.strip() for c in row.strip("|").split("|")]
    mean, ci = cells[1].split(" ", 1)
    low, high = (float(x) for x in ci.strip("[]").split(","))
    assert float(mean) == round(successes / episodes, 2)
    assert low <= float(mean) <= high
    assert row in (REPO / "docs/results/dragmesh_per_object/methods/README.md").read_text()
