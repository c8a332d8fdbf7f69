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
    assert main(["policies"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert set(listed) == set(shipped_policies()) and G1_POLICIES
    for name, row in listed.items():
        assert row["bytes"] > 0 and row["task"] and row["command"].startswith("contactmimic "), name


@pytest.mark.parametrize("name", G1_POLICIES)
def test_every_shipped_g1_policy_runs_50_steps_in_the_deploy_runner(name, capsys):
    assert main(["deploy", name, "--steps", "50"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 50 and summary["min_pelvis_height"] > 0.5  # standing, 1 s in


@pytest.mark.slow
@pytest.mark.parametrize("name", G1_POLICIES)
def test_the_shipped_record_reproduces(name):
    """The record's short seeded evaluation, rerun on the shipped file, gives its figures
    (``scripts/ship_policy.py`` wrote them, to three decimals): millimetres within 1 mm, fractions
    within 0.02, terminations exactly. That is far under what separates two checkpoints of one
    training (the records' candidates differ by 5-25 mm and 0.05-0.2), so it still names the file.

    Why not the three decimals: the evaluation is seeded, so one machine repeats it exactly, but a CPU
    of another family rounds differently (onnxruntime's GEMM kernels, for one, are chosen per CPU at run
    time) and a closed-loop rollout carries the difference on. Measured on 2026-12-22 on an AMD EPYC
    without AVX-512, against records written on another machine: pick up box's MPJPE 102.818 mm
    against 102.788 and its other pairs 0.374 against 0.382, kick chair's MPJPE 85.965 against 85.966;
    the other eight to the record's three decimals."""
    from contactmimic.eval.contact_eval import evaluate_contact
    from contactmimic.policies import SHIPPED_DIR

    block = shipped_record(name)["reproduce"]
    words = block["command"].split()
    episodes, start = int(words[words.index("--episodes") + 1]), words[words.index("--start") + 1]
    conditions = tuple(block["metrics"])
    results = evaluate_contact({"shipped": [str(SHIPPED_DIR / f"{name}.onnx")]}, episodes=episodes, start=start,
                               conditions=conditions, num_threads=1)
    for r in results["results"]:
        for key, value in block["metrics"][r["condition"]].items():
            got = r["metrics"][key]["mean"]
            tolerance = 0.0 if key == "terminated" else 1.0 if key.endswith("_mm") else 0.02
            assert abs(got - value) <= tolerance + 1e-9, (name, r["condition"], key, got, value)
