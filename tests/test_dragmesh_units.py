"""A DragMesh-2 sweep in units (each training evaluated as one job, one small file) gives the grouped
sweep's results and continues from a results folder with nothing trained on disk. Its own module, so
pytest-xdist runs it beside the other sweep tests (--dist loadscope keeps a module on one worker)."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import pytest

from contactmimic.bench.dragmesh import DragmeshCfg, run_dragmesh
from contactmimic.errors import ConfigError


@pytest.mark.slow
def test_dragmesh_units_give_the_grouped_results_and_continue_from_a_results_folder(tmp_path):
    """A units sweep (train and evaluate each (object, method, seed) as one job) writes the rows and
    the curve the grouped evaluation writes; restored from a results folder's units/ it trains
    nothing; a missing unit shows in the coverage."""
    from contactmimic.bench.dragmesh import merge_units, unit_path

    cfg = DragmeshCfg(
        objects=("drawer_wide",),
        methods=("state_only",),
        baselines=("parallel_jaw",),
        seeds=(0, 1),
        iterations=1,
        num_envs=4,
        num_steps_per_env=8,
        episodes=2,
        damping_levels=(4.0,),
        out=str(tmp_path / "grouped"),
        video=False,
        workers=1,
        checkpoints=("best", "last"),
        ema=0.5,
    )
    run_dragmesh(cfg)
    grouped = json.loads((tmp_path / "grouped" / "results.json").read_text())
    units = replace(cfg, out=str(tmp_path / "units"), units=True)
    shutil.copytree(tmp_path / "grouped" / "train", tmp_path / "units" / "train")  # the same trainings
    run_dragmesh(units)
    by_units = json.loads((tmp_path / "units" / "results.json").read_text())

    def keyed(rows):
        return {(r["method"], r["object"], r["damping"], r["mode"]): r for r in rows}

    assert keyed(by_units["results"]) == keyed(grouped["results"]) and len(grouped["results"]) == 3 * 2 + 1
    assert sorted(by_units["curve"]["rows"], key=str) == sorted(grouped["curve"]["rows"], key=str)
    assert (
        by_units["seeds"]
        == grouped["seeds"]
        == {"state_only": [0, 1], "state_only_last": [0, 1], "state_only_ema": [0, 1], "parallel_jaw": [0]}
    )
    assert by_units["coverage"] == {"state_only": {"done": 2, "of": 2}, "parallel_jaw": {"done": 1, "of": 1}}

    unit_path(units, "drawer_wide", "state_only", 1).unlink()  # the folder as committed part-way
    elsewhere = replace(units, out=str(tmp_path / "elsewhere"), restore_from=str(tmp_path / "units"), seeds=(0,))
    run_dragmesh(elsewhere)
    assert not (tmp_path / "elsewhere" / "train").exists()  # nothing trained
    rows, _ = merge_units(replace(units, out=str(tmp_path / "elsewhere"), seeds=(0, 1)))
    assert {tuple(r["episodes_by_seed"]) for r in rows if r["method"] == "state_only"} == {("0",)}
    with pytest.raises(ConfigError, match="units"):
        DragmeshCfg(restore_from=str(tmp_path))
    with pytest.raises(ConfigError, match="no units/"):
        run_dragmesh(replace(units, out=str(tmp_path / "x"), restore_from=str(tmp_path / "grouped")))
