"""The taxel layout: totals, index ranges, the sparse view on a hand-made frame, normalization."""

from __future__ import annotations

import numpy as np
import pytest

from contactmimic.errors import ConfigError
from contactmimic.tactile.layout import RAW_MAX, Region, TaxelLayout, normalize


@pytest.fixture(scope="module")
def layout():
    return TaxelLayout.vendor()


def test_vendor_totals_and_regions(layout):
    assert layout.num_taxels == 1062
    sizes = {row["region"]: row["taxels"] for row in layout.table()}
    assert sizes["index_tip"] == 9 and sizes["index_nail"] == 96 and sizes["index_pad"] == 80
    assert sizes["thumb_middle"] == 9 and sizes["thumb_pad"] == 96 and sizes["palm"] == 112
    assert len(layout.regions) == 4 * 3 + 4 + 1
    assert len(layout.sparse_groups()) == 21  # 12 finger regions + 4 thumb regions + 5 palm zones
    # every taxel in exactly one sparse group
    covered = np.sort(np.concatenate([idx for _, idx in layout.sparse_groups()]))
    np.testing.assert_array_equal(covered, np.arange(1062))
    right, left = layout.positions("right"), layout.positions("left")
    assert right.shape == (1062, 3) and np.allclose(left[:, 0], -right[:, 0])


def test_sparse_pooling_on_a_hand_made_frame(layout):
    frame = np.zeros(1062, dtype=np.uint16)
    tip = layout.region("index_tip")
    frame[tip.start : tip.stop] = [0, 0, 0, 0, 900, 0, 0, 0, 0]  # one pressed taxel in the centre of the tip
    palm = layout.region("palm")
    grid = np.arange(palm.start, palm.stop).reshape(8, 14)
    frame[grid[:, 6:8].ravel()] = 4095  # the whole middle palm zone (2 columns) saturated
    frame[grid[0, 0]] = 240  # one taxel of zone 0 (8 x 3 = 24 taxels)
    sparse = layout.sparse(frame)
    names = [n for n, _ in layout.sparse_groups()]
    assert sparse.shape == (21,)
    assert sparse[names.index("index_tip")] == pytest.approx(100.0)  # 900 / 9
    assert sparse[names.index("palm_zone2")] == pytest.approx(4095.0)
    assert sparse[names.index("palm_zone0")] == pytest.approx(10.0)  # 240 / 24
    assert sparse[names.index("thumb_pad")] == 0.0
    assert layout.sparse(frame, pool="max")[names.index("index_tip")] == 900
    both = layout.sparse(np.stack([frame, frame]))  # batched over leading axes
    assert both.shape == (2, 21)
    with pytest.raises(ConfigError, match="pool"):
        layout.sparse(frame, pool="median")
    with pytest.raises(ConfigError, match="1062 taxels"):
        layout.sparse(frame[:-1])


def test_normalization():
    raw = np.array([0, 1, 2048, RAW_MAX], dtype=np.uint16)
    norm = normalize(raw)
    assert norm.dtype == np.float32 and norm[0] == 0.0 and norm[-1] == 1.0
    assert norm[2] == pytest.approx(2048 / 4095)
    with pytest.raises(ConfigError, match="0-4095"):
        normalize(np.array([4096], dtype=np.uint16))


def test_layout_file_round_trip_and_bad_layouts(layout, tmp_path):
    assert TaxelLayout.load(layout.save(tmp_path / "layout.json")) == layout
    with pytest.raises(ConfigError, match="without gaps"):
        TaxelLayout(
            (Region("index", "tip", 3, 3, 0, (0, 0, 0), 0.001), Region("index", "pad", 2, 2, 10, (0, 0, 0), 0.001))
        )
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ConfigError, match="regions"):
        TaxelLayout.load(tmp_path / "bad.json")


def test_unfolded_hand_places_every_taxel_once(layout):
    from contactmimic.tactile.viz import colorize, compose_frame, unfold

    values = np.arange(1062, dtype=float)
    canvas = unfold(layout, values)
    placed = canvas[~np.isnan(canvas)]
    np.testing.assert_array_equal(np.sort(placed), values)  # every taxel exactly once
    assert np.array_equal(unfold(layout, values, "left"), canvas[:, ::-1], equal_nan=True)
    image = colorize(canvas, vmax=1061, scale=3)
    assert image.shape == (canvas.shape[0] * 3, canvas.shape[1] * 3, 3) and image.dtype == np.uint8
    frame = compose_frame(layout, values, values, np.ones((4, 6)), (np.zeros((48, 64, 3), np.uint8),) * 2)
    assert frame.shape[0] % 2 == 0 and frame.shape[1] % 2 == 0 and frame.shape[1] >= 128
