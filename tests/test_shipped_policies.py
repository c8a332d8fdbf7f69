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
