"""``scripts/support_margin.py``: its summary by hand on a made-up margin, and its options' bad input."""

from __future__ import annotations

import numpy as np
import pytest
from tests.script_module import load_script

from contactmimic.errors import ConfigError


def test_the_frames_near_the_edge_and_their_longest_stretch():
    summary = load_script("support_margin").summary
    margin_t = np.array([-0.09, -0.04, -0.03, -0.08, -0.01, -0.02, -0.06, 0.01])  # m, + outside
    got = summary(margin_t, fps=2.0, near=0.05)
    assert got == {"min_inside_m": -0.01, "frames_near_edge": 0.625, "longest_near_edge_s": 1.0}


def test_options_are_the_clip_options_only():
    parse = load_script("support_margin").parse_options
    assert parse(["balance_lead_s=0.4", "balance_margin=0.07"]) == {"balance_lead_s": 0.4, "balance_margin": 0.07}
    with pytest.raises(ConfigError, match="KEY one of"):
        parse(["action_clip=10"])
    with pytest.raises(ConfigError, match="takes a number"):
        parse(["balance_margin=wide"])
