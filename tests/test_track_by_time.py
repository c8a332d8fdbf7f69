"""``scripts/track_by_time.py``: its rows by hand on two made-up episodes (one that ends early), and a
bad checkpoint in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from tests.script_module import load_script


def _episode(steps: int, policy_z: float, touching_from: int):
    """A log of ``steps`` steps, 2 bodies x 1 part: the reference's body 0 at 0.5 m, the policy's at
    ``policy_z``; body 1 touches the part from step ``touching_from`` on."""
    body_pos = np.zeros((steps, 2, 3))
    body_pos[:, 0, 2] = policy_z
    reference_pos = np.zeros((steps, 2, 3))
    reference_pos[:, 0, 2] = 0.5
    measured = np.zeros((steps, 2, 1), dtype=bool)
    measured[touching_from:, 1, 0] = True
    return SimpleNamespace(body_pos=body_pos, reference_pos=reference_pos, measured=measured)


def test_rows_pool_the_alive_steps_of_each_bin():
    by_time = load_script("track_by_time").by_time
    logs = [_episode(4, 0.4, touching_from=1), _episode(2, 0.7, touching_from=2)]  # the second ends after 2
    rows = by_time(logs, dt=0.5, body=0, bin_s=1.0, bodies=["pelvis", "torso"], parts=["backrest"])
    assert [r["t_s"] for r in rows] == [0.0, 1.0]
    assert [r["alive"] for r in rows] == [2, 1]
    first, second = rows
    assert first["policy_z_m"] == round((0.4 * 2 + 0.7 * 2) / 4, 3)  # four alive steps pooled
    assert first["height_error_m"] == round((-0.1 * 2 + 0.2 * 2) / 4, 3)
    assert first["touching"] == {"torso-backrest": 0.25}  # one step of four
    assert second == {
        "t_s": 1.0,
        "alive": 1,
        "reference_z_m": 0.5,
        "policy_z_m": 0.4,
        "height_error_m": -0.1,
        "touching": {"torso-backrest": 1.0},
    }


def test_a_missing_checkpoint_is_one_line(tmp_path: Path):
    script = Path(__file__).resolve().parents[1] / "scripts" / "track_by_time.py"
    run = subprocess.run([sys.executable, str(script), str(tmp_path / "nope.pt")], capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.startswith("error:") and len(run.stderr.strip().splitlines()) == 1
