"""The shipped policies: the listing command names every one with the record of how it was trained,
and every shipped G1 policy loads in the deployment runner and runs 50 control steps there (1 kHz PD,
encoders and IMU) without falling, from its name alone."""

from __future__ import annotations

import json

import pytest

from contactmimic.cli import main
from contactmimic.policies import shipped_policies, shipped_record

G1_POLICIES = sorted(n for n in shipped_policies() if shipped_record(n).get("task", "").startswith("motion-"))


def test_the_listing_names_every_shipped_policy_with_its_record(capsys):
    assert main(["policies", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert set(listed) == set(shipped_policies()) and G1_POLICIES
    for name, row in listed.items():
        assert row["bytes"] > 0 and row["task"] and row["command"].startswith("contactmimic "), name


def test_the_listing_table_has_a_row_per_policy_with_its_recorded_figures(capsys):
    assert main(["policies"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {
        cells[0]: cells
        for cells in ([c.strip() for c in line.strip("|").split("|")] for line in lines[2:])
        if len(cells) == 8
    }
    assert set(rows) == set(shipped_policies())
    kicked = shipped_record("wipe_whiteboard")["results"]["kicked"]
    on, off = kicked["original-on"], kicked["original-off"]
    assert rows["wipe_whiteboard"][1] == "motion-wipe_whiteboard"
    assert rows["wipe_whiteboard"][5] == f"{on['contact_steps_motion']:.2f} / {off['contact_steps_motion']:.2f}"
    assert rows["wipe_whiteboard"][6] == f"{on['terminated']:.2f} / {off['terminated']:.2f}"
    assert rows["pica-drawer_wide"][5:] == ["-", "-", "-"]  # the hand's demo policy records no protocol


def test_a_policy_row_by_hand(tmp_path):
    from contactmimic.policies.listing import policy_row

    path = tmp_path / "p.onnx"
    path.write_bytes(b"x" * 1_500_000)
    record = {
        "task": "motion-x",
        "env_steps": 4_608_000,
        "shipped": "2026-12-24",
        "results": {
            "kicked": {
                "original-on": {"contact_steps_motion": 0.456, "terminated": 0.125, "mpjpe_root_mm": 101.6},
                "original-off": {"contact_steps_motion": 0.004, "terminated": 0.0625},
            }
        },
    }
    assert policy_row("p", path, record) == (
        "p",
        "motion-x",
        "4.61",
        "1.50",
        "2026-12-24",
        "0.46 / 0.00",
        "0.12 / 0.06",
        "102",
    )
    assert policy_row("q", path, {})[2:] == ("-", "1.50", "-", "-", "-", "-")


@pytest.mark.parametrize("name", G1_POLICIES)
def test_every_shipped_g1_policy_runs_50_steps_in_the_deploy_runner(name, capsys):
    assert main(["deploy", name, "--steps", "50"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 50 and summary["min_pelvis_height"] > 0.5  # standing, 1 s in


@pytest.mark.slow
@pytest.mark.parametrize("name", G1_POLICIES)
def test_the_shipped_record_reproduces(name):
    """The record's short seeded evaluation, rerun on the shipped file, gives its figures: to the
    record's three decimals on a machine whose fingerprint the record lists (``machines``: same CPU
    family and numeric libraries; ``scripts/record_reproduction.py`` adds one), and elsewhere within the
    rounding a CPU of another family brings (``contactmimic.eval.reproduction.rounding_bound``: 1 mm,
    0.02, terminations exactly), far under what separates two checkpoints of one training.

    Why not three decimals everywhere: the evaluation is seeded, so one machine repeats it exactly, but
    onnxruntime's and MuJoCo's kernels are chosen per CPU at run time and a closed-loop rollout carries
    the difference on. Measured on 2026-12-22 on an AMD EPYC without AVX-512, against records written
    on another machine: pick up box's MPJPE 102.818 mm against 102.788 and its other pairs 0.374
    against 0.382, kick chair's MPJPE 85.965 against 85.966; the other eight to the three decimals."""
    from contactmimic.eval.contact_eval import evaluate_contact
    from contactmimic.eval.reproduction import figures_for_this_machine, rounding_bound
    from contactmimic.policies import SHIPPED_DIR

    block = shipped_record(name)["reproduce"]
    expected, exact = figures_for_this_machine(block)
    words = block["command"].split()
    episodes, start = int(words[words.index("--episodes") + 1]), words[words.index("--start") + 1]
    conditions = tuple(expected)
    results = evaluate_contact(
        {"shipped": [str(SHIPPED_DIR / f"{name}.onnx")]},
        episodes=episodes,
        start=start,
        conditions=conditions,
        num_threads=1,
    )
    for r in results["results"]:
        for key, value in expected[r["condition"]].items():
            got = r["metrics"][key]["mean"]
            if exact:
                assert round(got, 3) == value, (name, r["condition"], key, got, value, "exact on this machine")
            else:
                assert abs(got - value) <= rounding_bound(key) + 1e-9, (name, r["condition"], key, got, value)
