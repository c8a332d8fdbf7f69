"""``scripts/contact_pairs.py``: a policy's most touched (body, part) pairs, largest share first,
named from the G1's contact bodies and the chair's parts; bad input is one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.script_module import load_script

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts/contact_pairs.py"


def test_the_pairs_are_the_sensor_s_ranked_by_their_share():
    from contactmimic.assets.g1.bodies import CONTACT_BODIES
    from contactmimic.policies import shipped_policies

    policy = str(shipped_policies()["sit_and_squat"])
    shares = load_script("contact_pairs").pair_shares(policy, "original-on", episodes=2, start="still", top=5)
    assert len(shares) == 5
    values = list(shares.values())
    assert values == sorted(values, reverse=True) and all(0.0 <= v <= 1.0 for v in values)
    for pair in shares:
        body, part = pair.split("/")
        assert body in CONTACT_BODIES and part in ("seat", "backrest", "legs"), pair  # G1 bodies, chair parts


def test_bad_input_is_one_line(tmp_path):
    for args, message in (
        ([str(tmp_path / "none.onnx")], f"no policy file {tmp_path / 'none.onnx'}"),
        (["sit_and_squat", "--start", "fast"], "unknown start 'fast'; valid: ['kicked', 'still']"),
        (["sit_and_squat", "--top", "0"], "--episodes and --top must be >= 1"),
    ):
        out = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)
        assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
