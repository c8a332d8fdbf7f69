"""``scripts/dragmesh_combined.py``: the per-object study and the methods' units joined into one
results file, on a slice of the committed data (the study's PICA rows on one object, the GRU's seed 0
on all seven and a seed part-way), checked against the units it was made from; the seed labels of a joined report; a
missing input as one line."""

from __future__ import annotations

import gzip
import json
import shutil
import subprocess
import sys
from pathlib import Path

from tests.script_module import load_script

from contactmimic.eval.report import _labels

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts/dragmesh_combined.py"
STUDY = REPO / "docs/results/dragmesh_per_object/results.json.gz"
UNITS = REPO / "docs/results/dragmesh_per_object/methods/units"


def test_the_joined_file_holds_both_sources_rows_and_their_coverage(tmp_path):
    """The study sliced to PICA on door_left; the GRU's seed 0 on all seven objects (committed) and a
    seed 1 on door_left only (seed 0's unit relabelled): seed 1 is left out of the means, since a seed
    part-way would weight its one object as much as seed 0's seven, and counted in the coverage."""
    study = json.loads(gzip.decompress(STUDY.read_bytes()))
    study["results"] = [r for r in study["results"] if r["object"] == "door_left" and r["method"].startswith("pica")]
    study["curve"]["rows"] = [r for r in study["curve"]["rows"] if r["object"] == "door_left" and r["method"] == "pica"]
    for src in UNITS.glob("*/gru_s0.json.gz"):
        (tmp_path / "units" / src.parent.name).mkdir(parents=True)
        shutil.copy(src, tmp_path / "units" / src.parent.name)
    partial = json.loads(gzip.decompress((UNITS / "door_left/gru_s0.json.gz").read_bytes()))
    for r in partial["results"]:
        r["episodes_by_seed"] = {"1": r["episodes_by_seed"]["0"]}
    (tmp_path / "units/door_left/gru_s1.json.gz").write_bytes(gzip.compress(json.dumps(partial).encode()))

    data = load_script("dragmesh_combined").combined(study, tmp_path)

    methods = {r["method"] for r in data["results"]}
    assert methods == {"pica", "pica_last", "pica_ema", "gru", "gru_last", "gru_ema"}
    successes, episodes = 0, 0
    for path in UNITS.glob("*/gru_s0.json.gz"):
        unit = json.loads(gzip.decompress(path.read_bytes()))
        x4 = next(r for r in unit["results"] if (r["method"], r["damping"], r["mode"]) == ("gru", 4.0, "deterministic"))
        successes += sum(e["success_demo"] for e in x4["episodes_by_seed"]["0"])
        episodes += len(x4["episodes_by_seed"]["0"])
    by = data["summary"]["gru"]["deterministic"]["by_damping"]["4.0"]
    assert episodes == 140 and by["success_demo"]["mean"] == successes / episodes
    assert data["seeds"]["gru"] == [0] and data["seeds"]["pica"] == [0, 1, 2]
    assert data["coverage"]["gru"] == {"done": 8, "of": 21}
    assert data["coverage"]["flat_history"] == {"done": 0, "of": 21}
    assert data["coverage"]["pica"] == {"done": 21, "of": 21}  # the study's own objects x seeds
    assert {r["method"] for r in data["curve"]["rows"]} == {"pica", "gru"}


def test_a_joined_report_labels_the_learned_methods_short_of_seeds():
    results = {
        "seeds": {"pica": [0, 1, 2], "gru": [0], "gla_no_pica": [0, 1], "adaptive": [0]},
        "summary": {
            "pica": {"deterministic": {}, "stochastic": {}},
            "gru": {"deterministic": {}, "stochastic": {}},
            "gla_no_pica": {"deterministic": {}, "stochastic": {}},
            "adaptive": {"deterministic": {}},
        },
    }
    assert _labels(results) == {
        "pica": "pica",
        "gru": "gru (seed 0)",
        "gla_no_pica": "gla_no_pica (seeds 0, 1)",
        "adaptive": "adaptive",
    }
    results["seeds"] = {m: [0, 1, 2] for m in results["seeds"]}
    assert set(_labels(results).values()) == set(results["summary"])


def test_a_missing_input_is_one_line(tmp_path):
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--units", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert out.returncode == 2
    assert out.stderr.strip() == f"dragmesh_combined.py: no such file or folder: {tmp_path / 'nowhere' / 'units'}"
