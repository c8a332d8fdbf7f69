"""scripts/choose_checkpoint.py's rules on hand-made figures: the fewest kicked falls with the still-start
tie-break, the switching candidates first under --prefer-switch, the replacement rule's three cases, the cache's
names (the earlier evaluations keep theirs), and bad input in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from script_module import SCRIPTS, load_script

cc = load_script("choose_checkpoint")


def start(terminated, mpjpe, on_ci=(0.2, 0.3), off_ci=(0.0, 0.1)):
    """One start's figures, command on and off alike but for the motion's pairs' CIs."""
    row = {"terminated": terminated, "mpjpe_root_mm": mpjpe}
    return {
        "original-on": row | {"contact_steps_motion_ci95": list(on_ci)},
        "original-off": row | {"contact_steps_motion_ci95": list(off_ci)},
    }


OVERLAP = {"on_ci": (0.1, 0.3), "off_ci": (0.05, 0.2)}


def candidate(kicked_terminated, still_mpjpe, switch=True):
    ci = {} if switch else OVERLAP
    return {"kicked": start(kicked_terminated, 100.0, **ci), "still": start(0.0, still_mpjpe, **ci)}


def test_switches_is_on_ci_above_off_ci():
    assert cc.switches(start(0.1, 100))
    assert not cc.switches(start(0.1, 100, **OVERLAP))
    assert not cc.switches({"original-on": {"terminated": 0.1}, "original-off": {"terminated": 0.1}})  # no CI logged


def test_fewest_falls_then_still_error():
    figures = {500: candidate(0.22, 90), 650: candidate(0.16, 110), 749: candidate(0.19, 95)}
    assert cc.choose(figures, 0.05) == 749  # 0.19 ties 0.16 within 0.05 (0.22 does not); 95 mm beats 110
    assert cc.choose(figures, 0.02) == 650


def test_prefer_switch_keeps_the_switching_ones():
    figures = {500: candidate(0.05, 90, switch=False), 650: candidate(0.22, 110), 749: candidate(0.30, 95)}
    assert cc.choose(figures, 0.03) == 500
    assert cc.choose_switching(figures) == 650  # 500 falls least but does not switch
    none_switch = {it: candidate(f, 100, switch=False) for it, f in ((500, 0.3), (650, 0.1))}
    assert cc.choose_switching(none_switch) == 650  # none switches: the rule over all


def test_replacement_rule_cases():
    shipped_flat = candidate(0.20, 100, switch=False)
    # switches where the shipped one does not: may fall up to 0.05 more
    assert cc.replaces(candidate(0.25, 105), shipped_flat)["replaces"]
    assert not cc.replaces(candidate(0.26, 105), shipped_flat)["replaces"]
    assert not cc.replaces(candidate(0.10, 111), shipped_flat)["replaces"]  # 11 mm worse
    # the same switching status: 0.05 fewer falls needed
    assert cc.replaces(candidate(0.15, 100, switch=False), shipped_flat)["replaces"]
    assert not cc.replaces(candidate(0.16, 100, switch=False), shipped_flat)["replaces"]
    # never a non-switching one over a switching one, however few its falls
    verdict = cc.replaces(candidate(0.0, 80, switch=False), candidate(0.3, 120))
    assert not verdict["replaces"] and verdict["shipped"]["switches"] and not verdict["chosen"]["switches"]


def test_cache_names_keep_the_earlier_files():
    run = Path("run")
    assert cc.cache_path(run, "model_749", "kicked", 16).name == "curve_model_749.json"
    assert cc.cache_path(run, "model_749", "still", 16).name == "curve_model_749_still.json"
    assert cc.cache_path(run, "against_sit_on_table", "still", 64).name == "curve_against_sit_on_table_still_e64.json"


def test_bad_input_one_line(tmp_path):
    script = str(SCRIPTS / "choose_checkpoint.py")
    for args, says in (
        ([str(tmp_path)], "no config.json"),
        ([str(tmp_path), "--against", "policy.pt"], "--against takes a shipped policy's .onnx"),
    ):
        out = subprocess.run([sys.executable, script, *args], capture_output=True, text=True)
        assert out.returncode != 0 and says in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_the_committed_sit_on_table_verdict_from_its_files(tmp_path):
    """Sit on table's committed evaluations (the eight checkpoints and the shipped policy, 64 episodes from both
    starts) put back as the run's cache give the committed verdict line, and ``--out`` without ``--ship`` writes the
    whole record (every candidate) and ships nothing."""
    import json
    import shutil

    repo = SCRIPTS.parent
    folder = repo / "docs/results/contact_sit_on_table/envs256_sym"
    run = tmp_path / "run"
    shutil.copytree(folder / "checkpoints_eval", run / "eval")
    shutil.copy(folder / "train_log/config.json", run / "config.json")
    iterations = ["400", "450", "500", "550", "600", "650", "700", "749"]
    for it in iterations:
        (run / f"model_{it}.pt").write_bytes(b"")  # never loaded: every evaluation is in the cache
    shipped = repo / "src/contactmimic/policies/sit_on_table.onnx"
    args = ["--iterations", *iterations, "--episodes", "64", "--prefer-switch", "--against", str(shipped)]
    out = subprocess.run(
        [sys.executable, str(SCRIPTS / "choose_checkpoint.py"), str(run), *args, "--out", str(tmp_path / "r.json")],
        capture_output=True,
        text=True,
        check=True,
        cwd=repo,
    )
    line, committed = json.loads(out.stdout), json.loads((folder / "chosen.json").read_text())
    assert line["chosen"] == committed["chosen"] == "model_650"
    assert (
        line["replacement"]["replaces"] is False and line["replacement"]["chosen"] == committed["replacement"]["chosen"]
    )
    record = json.loads((tmp_path / "r.json").read_text())
    assert list(record["candidates"]) == [f"model_{it}" for it in iterations]
    assert record["candidates"] == json.loads((folder / "record.json").read_text())["candidates"]
