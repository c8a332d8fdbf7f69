"""The ``contactmimic`` command: list, bench sim, and clear errors for bad input."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys

import pytest

from contactmimic.cli import main


def test_list_prints_one_task_per_line(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split("\t")[0] == "press"
    assert all("\t" in line for line in lines)


def test_bench_sim_prints_one_json_object():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "contactmimic.cli",
            "bench",
            "sim",
            "press",
            "--num-envs",
            "4",
            "--num-threads",
            "2",
            "--steps",
            "5",
            "--rounds",
            "2",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    result = json.loads(out)
    for key in ("env_steps_per_s", "raw_steps_per_s", "ratio", "mujoco_version", "mechanisms"):
        assert key in result
    assert result["num_envs"] == 4 and result["num_threads"] == 2
    assert result["ratio"] == pytest.approx(statistics.median(result["ratio_per_round"]))
    assert len(result["ratio_per_round"]) == 2 and all(r > 0 for r in result["ratio_per_round"])
    # (ratio of medians against median of ratios is a timing relation: on a loaded machine two rounds of
    # 5 steps can put them apart by more than half, so it is not asserted)
    assert set(result["mechanisms"]) == {"batch", "rollout", "threads"}


def test_bad_task_id_lists_valid_choices(capsys):
    assert main(["bench", "sim", "pres", "--steps", "1"]) == 2
    err = capsys.readouterr().err
    assert "Unknown task id 'pres'. Did you mean 'press'?" in err
    assert "Valid task ids: motion-kick_chair, " in err and "open-all, open-dishwasher, " in err
    assert "press, sit-chair." in err


def test_unknown_command_lists_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["trian"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown command 'trian'" in err
    assert "list, train, eval, export, play, policies, eval-contact, bench sim" in err


def test_bad_config_value_is_rejected(capsys):
    assert main(["bench", "sim", "press", "--num-envs", "0"]) == 2
    assert "must all be >= 1" in capsys.readouterr().err
