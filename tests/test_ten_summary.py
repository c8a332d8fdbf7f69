"""The ten-motion summary (``bench.ten``): the bar's checks by hand on made-up results, a missing motion
listed as not run, and the command's one-line error."""

import json
import subprocess
import sys
from pathlib import Path

from contactmimic.bench.ten import summary_row, ten_summary


def _m(mean, lo, hi):
    return {"mean": mean, "ci95": [lo, hi], "n": 16}


def _results(cm_on, cm_off, cm_term, cm_mm, kp_mm, prop=None):
    """``prop``: {condition: (displacement, lift)} of a free prop, None where the motion has none."""
    rows = []
    for method, on, off, term, mm in (
        ("contactmimic", cm_on, cm_off, cm_term, cm_mm),
        ("keypoint", _m(0.9, 0.8, 1.0), _m(0.9, 0.8, 1.0), (0.0, 0.0), kp_mm),
    ):
        for cond, share, t in (("original-on", on, term[0]), ("original-off", off, term[1])):
            rows.append(
                {
                    "method": method,
                    "condition": cond,
                    "metrics": {
                        "contact_steps_motion": share,
                        "terminated": _m(t, 0, 1),
                        "mpjpe_root_mm": _m(mm, mm - 5, mm + 5),
                        "object_displacement": _m(prop[cond][0], 0, 1) if prop else None,
                        "object_lift": _m(prop[cond][1], 0, 1) if prop else None,
                    },
                }
            )
    return {
        "results": rows,
        "sweep": {"seeds": [0, 1, 2], "iterations": 3000, "num_envs": 64, "num_steps_per_env": 24, "deployable": True},
    }


def test_the_bar_by_hand():
    good = summary_row("sit_and_squat", _results(_m(0.4, 0.3, 0.5), _m(0.01, 0.0, 0.02), (0.05, 0.10), 104.0, 95.0))
    assert good["env_steps"] == 3000 * 64 * 24 and good["deployable"] and good["seeds"] == 3
    assert good["meets"] == {"apart": True, "terminated": True, "mpjpe": True}  # 104 <= 1.1 x 95 = 104.5
    bad = summary_row("sit_and_squat", _results(_m(0.4, 0.2, 0.5), _m(0.1, 0.0, 0.21), (0.05, 0.11), 105.0, 95.0))
    assert bad["meets"] == {"apart": False, "terminated": False, "mpjpe": False}  # CIs touch; 0.11; 105 > 104.5


def test_the_error_is_not_compared_when_most_episodes_fall_and_uneven_seeds_are_shown(tmp_path):
    """A policy that falls in 0.6 of its episodes scores its error over their first steps: the bar's MPJPE
    check reads n/c rather than yes (90 <= 1.1 x 85 would pass); the baselines' seed count is shown beside
    CONTACTMimic's where it differs."""
    falls = _results(_m(0.4, 0.3, 0.5), _m(0.0, 0.0, 0.01), (0.6, 0.5), 90.0, 85.0)
    falls["methods"] = {"contactmimic": ["a", "b"], "keypoint": ["c"]}
    assert summary_row("sit_and_squat", falls)["meets"]["mpjpe"] == "n/c"
    edge = _results(_m(0.4, 0.3, 0.5), _m(0.0, 0.0, 0.01), (0.5, 0.7), 90.0, 85.0)  # on: exactly half
    assert summary_row("sit_and_squat", edge)["meets"]["mpjpe"] is True
    (tmp_path / "contact_sit_and_squat").mkdir()
    (tmp_path / "contact_sit_and_squat" / "results.json").write_text(json.dumps(falls))
    _, table = ten_summary(tmp_path, ["sit_and_squat"])
    assert "| sit and squat | 2 (keypoint 1), 4.61 M, deployable |" in table and "90 vs 85 (n/c)" in table


def test_every_motion_has_a_row(tmp_path):
    (tmp_path / "contact_wipe_whiteboard").mkdir()
    (tmp_path / "contact_wipe_whiteboard" / "results.json").write_text(
        json.dumps(_results(_m(0.4, 0.3, 0.5), _m(0.0, 0.0, 0.01), (0.0, 0.0), 90.0, 85.0))
    )
    rows, table = ten_summary(tmp_path, ["wipe_whiteboard", "kick_chair"])
    assert [r["run"] for r in rows] == [True, False]
    lines = table.splitlines()
    assert len(lines) == 4 and "| kick chair | not run |" in lines[3]
    assert "0.40 [0.30, 0.50]" in lines[2] and "90 vs 85 (yes)" in lines[2]


def test_a_free_props_displacement_and_lift_are_listed(tmp_path):
    (tmp_path / "contact_pick_up_box").mkdir()
    prop = {"original-on": (0.02, 0.17), "original-off": (0.0, 0.004)}  # lifted and put back / left alone
    (tmp_path / "contact_pick_up_box" / "results.json").write_text(
        json.dumps(_results(_m(0.4, 0.3, 0.5), _m(0.0, 0.0, 0.01), (0.0, 0.0), 90.0, 85.0, prop=prop))
    )
    _, table = ten_summary(tmp_path, ["pick_up_box"])
    assert "| 0.02 / 0.00 (0.17 / 0.00) |" in table.splitlines()[2]


def test_a_later_recipe_reads_its_own_subfolder(tmp_path):
    """``recipe="envs256_sym"`` reads ``contact_<motion>/envs256_sym/results.json`` and leaves the motion's own
    file to the first table: the two recipes' figures never mix; a motion without the subfolder is not run."""
    folder = tmp_path / "contact_sit_and_squat"
    (folder / "envs256_sym").mkdir(parents=True)
    old = _results(_m(0.2, 0.1, 0.3), _m(0.2, 0.1, 0.3), (0.4, 0.4), 129.0, 85.0)
    (folder / "results.json").write_text(json.dumps(old))
    (folder / "envs256_sym" / "results.json").write_text(
        json.dumps(_results(_m(0.4, 0.3, 0.5), _m(0.0, 0.0, 0.01), (0.05, 0.05), 100.0, 95.0))
    )
    (rows_old, _), (rows_new, table) = (
        ten_summary(tmp_path, ["sit_and_squat", "kick_chair"], recipe=r) for r in (None, "envs256_sym")
    )
    assert rows_old[0]["contactmimic"]["on"]["mean"] == 0.2 and rows_new[0]["contactmimic"]["on"]["mean"] == 0.4
    assert rows_new[0]["meets"]["terminated"] and not rows_old[0]["meets"]["terminated"]
    assert [r["run"] for r in rows_new] == [True, False] and "| kick chair | not run |" in table
    import pytest

    from contactmimic.errors import ConfigError

    with pytest.raises(ConfigError, match="one subfolder name"):
        ten_summary(tmp_path, ["sit_and_squat"], recipe="../contact_sit_and_squat")


def test_an_unknown_recipe_gets_one_line_naming_the_ones_there(tmp_path):
    (tmp_path / "contact_kick_chair" / "envs256_sym").mkdir(parents=True)
    (tmp_path / "contact_kick_chair" / "envs256_sym" / "results.json").write_text("{}")
    cmd = [sys.executable, "-m", "contactmimic.cli", "bench", "ten", "--results", str(tmp_path), "--recipe", "envs512"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "--recipe envs512" in proc.stderr and "envs256_sym" in proc.stderr


def test_the_recipe_reading_of_lean_on_backrest_1_from_its_committed_files():
    """``scripts/recipe_reading.py`` on the committed files: the 64-world seed 0 terminated 8 and 9 of 16
    (on / off: 0.531), the 256-world mirror recipe 3 and 3 (0.188), 94 against 92 mm: the reading holds, the
    figures the ten-motion README states."""
    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, str(repo / "scripts/recipe_reading.py"), "lean_on_backrest_1"],
        capture_output=True,
        text=True,
        check=True,
    )
    row = json.loads(out.stdout)
    assert row["study_64_worlds_s0"]["terminated"] == round((8 + 9) / 32, 3)
    assert row["recipe_s0"]["terminated"] == round(6 / 32, 3)
    assert 90 < row["recipe_s0"]["mpjpe_root_mm"] < row["study_64_worlds_s0"]["mpjpe_root_mm"] < 96
    assert row["reading"] == {
        "falls": True,
        "mpjpe": True,
        "holds": True,
        "rule": "terminated 0.10 lower, MPJPE <= +10 mm",
    }
    # shipped from this run: the verdict is read against the record it replaced (the 64-world 2500th)
    assert row["replacement"]["already_shipped"] and row["replacement"]["replaces"]
    assert "contact_lean_on_backrest_1/train" in row["replacement"]["shipped_source"]


def test_the_replacement_floor_reads_the_fresh_falls_test():
    """Sit in front of table's shipped policy is under the bar (3 of 32 kicked): its 650th is 0.09 lower, not 0.10, and
    on the fresh 64-episode test falls in 10 against 16, more than the 6 the floor allows: not replaced either way."""
    repo = Path(__file__).resolve().parents[1]
    script = [sys.executable, str(repo / "scripts/recipe_reading.py"), "sit_in_front_of_table"]
    rep = json.loads(subprocess.run(script, capture_output=True, text=True, check=True).stdout)["replacement"]
    # the record keeps each condition's mean to 3 digits (2 / 16 = 0.125, 1 / 16 = 0.062)
    assert rep["chosen"] == "model_650" and abs(rep["shipped_figures"]["kicked_terminated"] - 3 / 32) < 1e-3
    assert rep["as_written"] is False and rep["floor_test"] == {"chosen": 10, "shipped": 16}
    assert rep["replaces"] is False and not rep["already_shipped"]


def test_bad_folder_gets_one_line(tmp_path):
    cmd = [sys.executable, "-m", "contactmimic.cli", "bench", "ten", "--results", str(tmp_path / "none")]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not a folder" in proc.stderr


def test_a_broken_results_file_is_named(tmp_path):
    import pytest

    from contactmimic.errors import ConfigError

    (tmp_path / "contact_kick_chair").mkdir()
    (tmp_path / "contact_kick_chair" / "results.json").write_text('{"results": [')
    with pytest.raises(ConfigError, match=r"contact_kick_chair/results\.json is not a readable"):
        ten_summary(tmp_path, ["kick_chair"])


def test_motion_tables_print_the_committed_readme_figures():
    """``scripts/motion_tables.py`` on lean on backrest II's committed JSON (the 64-world run and the record that chose
    its shipped checkpoint until 2026-12-25) prints the rows its README shows."""
    repo = Path(__file__).resolve().parents[1]
    folder = repo / "docs/results/contact_lean_on_backrest_2"
    script = str(repo / "scripts/motion_tables.py")
    out = subprocess.run(
        [
            sys.executable,
            script,
            str(folder / "results.json"),
            str(folder / "chosen_64worlds.json"),
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    readme = (folder / "README.md").read_text()
    rows = [line for line in out.splitlines() if line.startswith(("| on", "| off", "| kicked", "| still", "- `model"))]
    assert len(rows) == 9 and all(row in readme for row in rows)
    missing = subprocess.run([sys.executable, script, "nowhere.json"], capture_output=True, text=True)
    assert missing.returncode == 2 and missing.stderr.strip() == "motion_tables.py: no such file: nowhere.json"
    not_a_record = subprocess.run(
        [sys.executable, script, str(folder / "results.json"), str(folder / "results.json")],
        capture_output=True,
        text=True,
    )
    assert not_a_record.returncode == 2 and not_a_record.stderr.count("\n") == 1
    assert "not a shipping record" in not_a_record.stderr


def test_a_motion_whose_episodes_all_end_before_its_first_contact(tmp_path):
    """step foot on chair: every episode falls before the foot's contact, so the motion's share is
    undefined in every episode (None); the row says so instead of hiding the training."""
    (tmp_path / "contact_step_foot_on_chair").mkdir()
    (tmp_path / "contact_step_foot_on_chair" / "results.json").write_text(
        json.dumps(_results(None, None, (1.0, 1.0), 150.0, 95.0))
    )
    rows, table = ten_summary(tmp_path, ["step_foot_on_chair"])
    assert rows[0]["contactmimic"]["on"] is None and rows[0]["meets"]["apart"] is False
    assert "never reached" in table.splitlines()[2] and "1.00 / 1.00 (**no**)" in table.splitlines()[2]


def test_the_rule_from_the_fifth_motion_is_read_from_chosen_json(tmp_path):
    """From the fifth motion on, ``chosen.json``'s last line carries choose_checkpoint's own verdict (both policies
    on the same 64-episode protocol); recipe_reading reports it as it is, beside the unchanged reading."""
    repo = Path(__file__).resolve().parents[1]
    src = repo / "docs/results/contact_sit_and_squat"
    dst = tmp_path / "contact_sit_and_squat"
    (dst / "envs256_sym").mkdir(parents=True)
    (dst / "results.json").write_bytes((src / "results.json").read_bytes())
    (dst / "envs256_sym/results.json").write_bytes((src / "envs256_sym/results.json").read_bytes())
    verdict = {
        "chosen": {"switches": True, "kicked_terminated": 0.2, "still_mpjpe_root_mm": 110.0},
        "shipped": {"switches": False, "kicked_terminated": 0.18, "still_mpjpe_root_mm": 104.0},
        "replaces": True,
        "shipped_policy": "src/contactmimic/policies/sit_and_squat.onnx",
    }
    line = {"chosen": "model_600", "kicked": {}, "switches": True, "replacement": verdict}
    (dst / "envs256_sym/chosen.json").write_text(json.dumps(line) + "\n")
    script = [sys.executable, str(repo / "scripts/recipe_reading.py"), "sit_and_squat", "--results", str(tmp_path)]
    row = json.loads(subprocess.run(script, capture_output=True, text=True, check=True).stdout)
    assert row["reading"]["holds"]  # the committed reading, unchanged
    rep = row["replacement"]
    assert rep["replaces"] and rep["chosen"] == "model_600" and rep["switches"] == {"chosen": True, "shipped": False}
    table = subprocess.run([*script, "--markdown"], capture_output=True, text=True, check=True).stdout
    # the package's sit_and_squat comes from that recipe's run (its record's source checkpoint): "(shipped)"
    assert "model_600: 0.20, 110 vs 0.18, 104; switches: yes vs no (64 episodes) | yes (shipped) |" in table
    (tmp_path / "policies").mkdir()
    (tmp_path / "policies/sit_and_squat.json").write_text(
        json.dumps({"source_checkpoint": "runs/contact_x/model_1.pt"})
    )
    table = subprocess.run(
        [*script, "--policies", str(tmp_path / "policies"), "--markdown"], capture_output=True, text=True, check=True
    ).stdout
    assert "(64 episodes) | yes |" in table  # not yet shipped from it
