"""Reproducing a shipped record on another machine: the fingerprint read from /proc/cpuinfo, the
choice between a machine's exact figures and the reference within the rounding bound, and the
recording script's refusal to record figures past that bound."""

from __future__ import annotations

from tests.script_module import load_script

from contactmimic.eval import reproduction
from contactmimic.eval.reproduction import figures_for_this_machine, numeric_fingerprint, rounding_bound

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 1
model name\t: AMD EPYC
flags\t\t: fpu sse4_2 avx avx2 fma bmi2
processor\t: 1
model name\t: something else
flags\t\t: avx512f
"""


def test_the_fingerprint_reads_the_first_processor(tmp_path):
    path = tmp_path / "cpuinfo"
    path.write_text(CPUINFO)
    model, simd = reproduction._cpuinfo(path)
    assert model == "AMD EPYC (family 25, model 1)"
    assert simd == ["sse4_2", "avx", "avx2", "fma"]  # the second processor's avx512f is not the first's
    here = numeric_fingerprint()
    assert set(here) == {"arch", "cpu", "simd", "libraries"} and here["libraries"]["mujoco"] == "4.0.1"


def test_a_listed_machine_gets_its_own_figures_exactly_and_others_the_reference():
    reference = {"original-on": {"terminated": 0.5, "mpjpe_root_mm": 102.788}}
    mine = {"original-on": {"terminated": 0.5, "mpjpe_root_mm": 102.818}}
    other = {"fingerprint": {**numeric_fingerprint(), "cpu": "another"}, "metrics": {"x": {}}}
    block = {"metrics": reference, "machines": [other]}
    assert figures_for_this_machine(block) == (reference, False)
    block["machines"].append({"fingerprint": numeric_fingerprint(), "metrics": mine})
    assert figures_for_this_machine(block) == (mine, True)
    assert figures_for_this_machine({"metrics": reference}) == (reference, False)  # records before machines


def test_the_rounding_bound_by_metric():
    assert rounding_bound("terminated") == 0.0
    assert rounding_bound("mpjpe_root_mm") == rounding_bound("mpjpe_global_mm") == 1.0
    assert rounding_bound("contact_steps_motion") == 0.02


def test_the_recording_script_refuses_figures_past_the_bound():
    outside_bound = load_script("record_reproduction").outside_bound
    reference = {"original-on": {"terminated": 0.5, "mpjpe_root_mm": 102.788, "contact_steps_other": 0.382}}
    assert (
        outside_bound(
            reference, {"original-on": {"terminated": 0.5, "mpjpe_root_mm": 102.818, "contact_steps_other": 0.374}}
        )
        == []
    )
    bad = outside_bound(
        reference, {"original-on": {"terminated": 1.0, "mpjpe_root_mm": 104.0, "contact_steps_other": 0.382}}
    )
    assert bad == ["original-on/terminated: 1.0 vs 0.5", "original-on/mpjpe_root_mm: 104.0 vs 102.788"]
    assert outside_bound(reference, {}) == [
        "original-on/terminated: None vs 0.5",
        "original-on/mpjpe_root_mm: None vs 102.788",
        "original-on/contact_steps_other: None vs 0.382",
    ]
