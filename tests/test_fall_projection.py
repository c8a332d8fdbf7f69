"""scripts/fall_projection.py: the hazard and the bar's factor by hand, a synthetic power-law log whose
projection is known in closed form, a flat curve that points nowhere, and bad input in one line."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from script_module import SCRIPTS, load_script

fp = load_script("fall_projection")

NUM_ENVS, STEPS_PER_ENV = 8, 4  # 32 env steps per iteration
LENGTH = 100.0  # mean episode length in control steps, every iteration


def write_run(run_dir, hazard_of_steps, iterations=200):
    """A training run directory as the bench writes one: config.json and rsl_rl's two scalars."""
    from torch.utils.tensorboard import SummaryWriter

    run_dir.mkdir()
    config = {"task": "motion-sit_and_squat", "num_envs": NUM_ENVS, "train_cfg": {"num_steps_per_env": STEPS_PER_ENV}}
    (run_dir / "config.json").write_text(json.dumps(config))
    with SummaryWriter(str(run_dir)) as writer:
        for it in range(iterations):
            h = hazard_of_steps((it + 1) * NUM_ENVS * STEPS_PER_ENV)
            writer.add_scalar("Episode_Termination/motion_end", 1.0 - h * LENGTH, it)
            writer.add_scalar("Train/mean_episode_length", LENGTH, it)


def test_hazard_and_factor_by_hand():
    # 0.3 of 100-step episodes fall: 0.003 per step; a 400-step clip then falls with 1 - e^-1.2
    assert fp.fall_hazard(np.array([0.7]), np.array([100.0]))[0] == pytest.approx(0.003)
    assert fp.clip_fall_probability(0.003, 400) == pytest.approx(1 - math.exp(-1.2))
    # from 0.19 to 0.10: log(0.9) / log(0.81) = 1/2, the hazard halves
    assert fp.hazard_drop_to_bar(0.19) == pytest.approx(0.5, abs=1e-12)
    assert fp.steps_multiple(-0.25, 0.5) == pytest.approx(16.0)  # 0.5 = m ** -0.25
    assert fp.steps_multiple(0.1, 0.5) is None and fp.steps_multiple(-0.2, 1.2) == 1.0


def test_power_law_log_projects_in_closed_form(tmp_path):  # and its plot is written
    slope = -0.5
    write_run(tmp_path / "run", lambda steps: 0.02 * steps**slope)
    out = fp.run_projection(tmp_path / "run", terminated=0.19)
    assert out["slope_per_log_env_step"] == pytest.approx(slope, abs=1e-3)
    end_m = 200 * NUM_ENVS * STEPS_PER_ENV / 1e6
    # the hazard must halve: 4x the env steps at slope -1/2
    assert out["env_steps_to_bar_M"] == pytest.approx(round(4 * end_m, 1))
    assert out["share_of_draws_declining"] == 1.0
    assert out["clip_control_steps"] == 400  # sit and squat: 8 s at 50 Hz
    fp.plot([("sit_and_squat", out["_env_steps"], out["_hazard"], out)], tmp_path / "trend.png")
    assert (tmp_path / "trend.png").read_bytes()[:4] == b"\x89PNG"


def test_flat_curve_points_nowhere(tmp_path):
    rng = np.random.default_rng(0)
    write_run(tmp_path / "run", lambda steps: 0.002 * (1 + 0.01 * rng.standard_normal()) * (steps / 1e3) ** 0.05)
    out = fp.run_projection(tmp_path / "run", terminated=0.3)
    assert out["slope_per_log_env_step"] > 0
    assert out["env_steps_to_bar_M"] is None


def test_bad_input_one_line(tmp_path):
    script = str(SCRIPTS / "fall_projection.py")
    missing = subprocess.run([sys.executable, script, f"{tmp_path}=0.2"], capture_output=True, text=True)
    assert missing.returncode != 0 and missing.stderr.strip().count("\n") == 0 and "config.json" in missing.stderr
    write_run(tmp_path / "run", lambda steps: 0.001)
    run = tmp_path / "run"
    for arg, says in (
        (f"{run}=1.5", "terminated must be in (0, 1)"),
        (str(run), "RUN=TERMINATED"),
        (f"{run}=most", "must be a number"),
    ):
        bad = subprocess.run([sys.executable, script, arg], capture_output=True, text=True)
        assert bad.returncode != 0 and says in bad.stderr and bad.stderr.strip().count("\n") == 0, bad.stderr
