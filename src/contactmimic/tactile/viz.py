"""Views of visual-tactile data: both hands unfolded into their regions, the carpet, episode videos
and dataset summaries.

The unfolded hand puts every region's grid on one canvas the way the hand is built: one column per
finger (tip on top, then nail, then pad; the thumb's middle pad between its nail and pad), the
thumb on the left of a right hand, the palm underneath; regions are separated by one empty cell
(NaN, drawn blank). Frames are composed as arrays (colour-mapped with matplotlib's colormaps,
scaled by whole-pixel repetition), so an episode's video costs no figure per frame.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from contactmimic.errors import check
from contactmimic.tactile.layout import RAW_MAX, TaxelLayout

_COLUMN_ORDER = ("thumb", "index", "middle", "ring", "little")
_PART_ORDER = ("tip", "nail", "middle", "pad")


def unfold(layout: TaxelLayout, values: np.ndarray, hand: str = "right") -> np.ndarray:
    """(H, W) canvas of one hand's readings (``values`` (num_taxels,)), NaN between regions."""
    values = np.asarray(values, dtype=np.float64)
    check(values.shape == (layout.num_taxels,), f"unfold: values must be ({layout.num_taxels},), got {values.shape}.")
    columns = [[r for p in _PART_ORDER for r in layout.regions if r.finger == f and r.part == p] for f in _COLUMN_ORDER]
    columns = [c for c in columns if c]
    widths = [max(r.cols for r in c) for c in columns]
    heights = [sum(r.rows for r in c) + len(c) - 1 for c in columns]
    palms = [r for r in layout.regions if r.part == "palm"]
    width = max(sum(widths) + len(widths) - 1, max((r.cols for r in palms), default=0))
    height = max(heights) + sum(r.rows + 1 for r in palms)
    canvas = np.full((height, width), np.nan)
    x = 0
    for column, w in zip(columns, widths, strict=True):
        y = 0
        for r in column:
            grid = values[r.start : r.stop].reshape(r.rows, r.cols)[::-1]  # fingertip at the top
            canvas[y : y + r.rows, x + (w - r.cols) // 2 : x + (w - r.cols) // 2 + r.cols] = grid
            y += r.rows + 1
        x += w + 1
    y = max(heights) + 1
    for r in palms:
        off = (width - r.cols) // 2
        canvas[y : y + r.rows, off : off + r.cols] = values[r.start : r.stop].reshape(r.rows, r.cols)
        y += r.rows + 1
    return canvas[:, ::-1] if hand == "left" else canvas  # the left hand is the mirror image


def colorize(canvas: np.ndarray, vmax: float = RAW_MAX, scale: int = 6, cmap: str = "inferno") -> np.ndarray:
    """(H * scale, W * scale, 3) uint8 RGB of a canvas; NaN cells white."""
    from matplotlib import colormaps

    norm = np.clip(np.nan_to_num(canvas, nan=0.0) / vmax, 0.0, 1.0)
    rgb = (colormaps[cmap](norm)[..., :3] * 255).astype(np.uint8)
    rgb[np.isnan(canvas)] = 255
    return np.repeat(np.repeat(rgb, scale, axis=0), scale, axis=1)


def _pad_to(image: np.ndarray, height: int) -> np.ndarray:
    extra = height - image.shape[0]
    return np.pad(image, ((0, max(extra, 0)), (0, 0), (0, 0)), constant_values=255)[:height]


def compose_frame(
    layout: TaxelLayout,
    left: np.ndarray,
    right: np.ndarray,
    carpet: np.ndarray | None = None,
    cameras: tuple[np.ndarray, ...] = (),
    scale: int = 6,
) -> np.ndarray:
    """One RGB frame: cameras side by side on top (if any), under them the left hand, the right hand
    and the carpet heatmaps. Dimensions are rounded to even numbers (for H.264)."""
    tiles = [colorize(unfold(layout, left, "left"), scale=scale), colorize(unfold(layout, right, "right"), scale=scale)]
    if carpet is not None:
        c = np.asarray(carpet, dtype=np.float64)
        cell = max(1, (tiles[0].shape[0] // max(c.shape[0], 1)))
        tiles.append(colorize(c, scale=cell))
    height = max(t.shape[0] for t in tiles)
    gap = np.full((height, scale, 3), 255, np.uint8)
    row = np.concatenate([x for t in tiles for x in (_pad_to(t, height), gap)][:-1], axis=1)
    if cameras:
        cams = np.concatenate(cameras, axis=1)
        width = max(cams.shape[1], row.shape[1])
        pad = lambda a: np.pad(a, ((0, 0), (0, width - a.shape[1]), (0, 0)), constant_values=255)  # noqa: E731
        row = np.concatenate([pad(cams), pad(row)], axis=0)
    h, w = row.shape[0] // 2 * 2, row.shape[1] // 2 * 2
    return np.ascontiguousarray(row[:h, :w])


def save_frame_heatmap(
    layout: TaxelLayout, left: np.ndarray, right: np.ndarray, carpet: np.ndarray | None, path: str | Path
) -> Path:
    """A PNG of one frame's tactile readings (both hands unfolded, the carpet), with titles and a colour bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("left hand", unfold(layout, left, "left")), ("right hand", unfold(layout, right, "right"))]
    if carpet is not None:
        panels.append(("carpet", np.asarray(carpet, dtype=float)))
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 4))
    for ax, (title, canvas) in zip(np.atleast_1d(axes), panels, strict=True):
        image = ax.imshow(np.ma.masked_invalid(canvas), cmap="inferno", vmin=0, vmax=RAW_MAX)
        ax.set_title(title)
        ax.axis("off")
    fig.colorbar(image, ax=axes, shrink=0.7, label="raw taxel value (0-4095)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def episode_video(
    dataset, episode: int, path: str | Path, *, layout: TaxelLayout | None = None, scale: int = 4
) -> Path:
    """An mp4 of one episode: its cameras side by side with the tactile heatmaps."""
    from contactmimic.video import write_mp4

    layout = layout or TaxelLayout.vendor()
    data = dataset.episode(episode)
    cams = [k for k, f in dataset.info["features"].items() if f["dtype"] == "video"]
    carpet = data.get("observation.tactile_carpet")
    frames = [
        compose_frame(
            layout,
            data["observation.tactile.left"][t],
            data["observation.tactile.right"][t],
            None if carpet is None else carpet[t],
            tuple(data[k][t] for k in cams),
            scale=scale,
        )
        for t in range(len(data["observation.tactile.left"]))
    ]
    write_mp4(frames, Path(path), int(dataset.info["fps"]))
    return Path(path)


def intensity(frames: np.ndarray) -> np.ndarray:
    """(T,) mean normalized tactile intensity of (T, num_taxels) raw readings."""
    return np.asarray(frames, dtype=np.float64).mean(axis=-1) / RAW_MAX


def summary_plot(dataset, path: str | Path) -> dict[str, list[float]]:
    """Per task, the mean tactile intensity (both hands) over normalized episode time, as a PNG;
    returns the curves (20 time bins per task)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = 20
    curves: dict[str, list[np.ndarray]] = {}
    for i, row in enumerate(dataset.episodes):
        data = dataset.episode(i, videos=False)
        both = intensity(np.concatenate([data["observation.tactile.left"], data["observation.tactile.right"]], axis=1))
        edges = np.linspace(0, len(both), bins + 1).astype(int)
        curve = np.array([both[a : max(b, a + 1)].mean() for a, b in itertools.pairwise(edges)])
        curves.setdefault(row["tasks"][0], []).append(curve)
    fig, ax = plt.subplots(figsize=(6, 4))
    out = {}
    for task, cs in curves.items():
        mean = np.mean(cs, axis=0)
        out[task] = mean.tolist()
        ax.plot(np.linspace(0, 1, bins), mean, label=f"{task} ({len(cs)} episodes)")
    ax.set_xlabel("episode time (normalized)")
    ax.set_ylabel("mean tactile intensity (x / 4095)")
    ax.legend()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return out


def press_patterns(
    dataset,
    path: str | Path,
    *,
    hand: str = "right",
    layout: TaxelLayout | None = None,
    hold: tuple[float, float] = (0.40, 0.75),
) -> dict[str, float]:
    """A PNG of each task's mean steady-press frame of one hand (unfolded, log color scale) and the
    share of that hand's taxels active in it (above 18 counts: three sigmas of the contact-patch
    model's default read noise); returns the shares by task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    layout = layout or TaxelLayout.vendor()
    by_task: dict[str, list[np.ndarray]] = {}
    for i, row in enumerate(dataset.episodes):
        frames = dataset.episode(i, videos=False)[f"observation.tactile.{hand}"].astype(np.float64)
        n = len(frames)
        by_task.setdefault(row["tasks"][0], []).append(frames[int(hold[0] * (n - 1)) : int(hold[1] * (n - 1)) + 1])
    tasks = sorted(by_task)
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.2 * len(tasks), 4.2), squeeze=False)
    active = {}
    for ax, task in zip(axes[0], tasks, strict=True):
        frames = np.concatenate(by_task[task])
        active[task] = float((frames > 18).mean())
        image = ax.imshow(
            np.clip(unfold(layout, frames.mean(axis=0), hand), 1.0, None),
            cmap="inferno",
            norm=LogNorm(vmin=1.0, vmax=RAW_MAX),
        )
        ax.set_title(f"{task}\n{100 * active[task]:.1f} % of taxels active", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.7, label="mean raw reading (log)")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return active
