"""Sanity probes of a tactile dataset: can a linear classifier read the pressure level, or the
object, from raw touch alone, on episodes it never saw?

If the touch signal carries pressure, a logistic regression on one frame's taxels separates strong
from weak presses and towel from sponge; if it cannot, no policy trained on that touch can be
expected to use pressure either, and dense and sparse touch cannot differ. The probe reads frames
of the steady press (episode phase ``HOLD``, where the scripted hands hold their depth and grip),
takes log(1 + raw) per taxel (dense, 2 x 1,062) or per pooled region (sparse, 2 x 21), standardizes
it on the training episodes, and reports held-out accuracy with every episode of a task either in
training or in test (a split by episode, never by frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactmimic.errors import ConfigError, check, unknown_name
from contactmimic.tactile.layout import TaxelLayout

HOLD = (0.40, 0.75)
"""Episode phase of the steady press in the generator's script (``synth._targets``)."""
TARGETS = ("pressure", "object")
VIEWS = ("dense", "sparse")


@dataclass(frozen=True)
class TouchFrames:
    """Hold-phase frames of a dataset: features per view and labels per target, episode ids."""

    dense: np.ndarray
    """(F, 2124) log(1 + raw) of both hands."""
    sparse: np.ndarray
    """(F, 42) log(1 + mean raw) per pooled region of both hands."""
    pressure: np.ndarray
    """(F,) 1 strong, 0 weak."""
    object: np.ndarray
    """(F,) 1 sponge, 0 towel."""
    episode: np.ndarray
    """(F,) episode index of each frame."""
    task: np.ndarray
    """(F,) the task string of each frame."""


def hold_frames(dataset_root: str | Path, layout: TaxelLayout | None = None) -> TouchFrames:
    """The steady-press frames of every episode of the dataset at ``dataset_root``."""
    from contactmimic.tactile.dataset import Dataset

    layout = layout or TaxelLayout.vendor()
    ds = Dataset.open(dataset_root)
    dense, sparse, pressure, obj, episode, task = [], [], [], [], [], []
    for i, row in enumerate(ds.episodes):
        e = ds.episode(i, videos=False)
        hands = [e["observation.tactile.left"], e["observation.tactile.right"]]
        n = len(hands[0])
        frames = slice(int(HOLD[0] * (n - 1)), int(HOLD[1] * (n - 1)) + 1)
        raw = np.concatenate([h[frames] for h in hands], axis=1).astype(np.float64)
        pooled = np.concatenate([layout.sparse(h[frames]) for h in hands], axis=1)
        name = row["tasks"][0]
        dense.append(np.log1p(raw))
        sparse.append(np.log1p(pooled))
        count = len(raw)
        pressure.append(np.full(count, int(e["pressure"][0])))
        obj.append(np.full(count, int(name.lower().startswith("sponge"))))
        episode.append(np.full(count, i))
        task.append(np.full(count, name, dtype=object))
    check(len(dense) > 0, f"touch probe: {dataset_root} has no episodes.")
    cat = np.concatenate
    return TouchFrames(
        dense=cat(dense),
        sparse=cat(sparse),
        pressure=cat(pressure),
        object=cat(obj),
        episode=cat(episode),
        task=cat(task),
    )


def held_out_split(frames: TouchFrames, test_fraction: float = 0.34, seed: int = 0) -> np.ndarray:
    """(F,) bool: True for frames of test episodes; per task, a ``test_fraction`` of its episodes
    (at least one, and at least one left for training)."""
    rng = np.random.default_rng(seed)
    test = np.zeros(len(frames.episode), dtype=bool)
    for name in np.unique(frames.task):
        episodes = np.unique(frames.episode[frames.task == name])
        if len(episodes) < 2:
            raise ConfigError(f"touch probe: task {name!r} has {len(episodes)} episode; a held-out split needs 2.")
        k = min(max(1, round(test_fraction * len(episodes))), len(episodes) - 1)
        test |= np.isin(frames.episode, rng.choice(episodes, size=k, replace=False))
    return test


def probe_accuracy(frames: TouchFrames, target: str, view: str, test: np.ndarray | None = None, seed: int = 0) -> float:
    """Held-out accuracy of a logistic regression reading ``target`` from one frame's ``view``."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if target not in TARGETS:
        raise unknown_name("probe target", target, TARGETS)
    if view not in VIEWS:
        raise unknown_name("touch view", view, VIEWS)
    x, y = getattr(frames, view), getattr(frames, target)
    test = held_out_split(frames, seed=seed) if test is None else test
    check(len(np.unique(y[~test])) == 2, f"touch probe: the training episodes hold one {target} class only.")
    model = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000))
    model.fit(x[~test], y[~test])
    return float((model.predict(x[test]) == y[test]).mean())


def probe_table(dataset_root: str | Path, seeds: tuple[int, ...] = (0, 1, 2)) -> dict:
    """Accuracy of every (target, view) over ``seeds`` held-out splits: mean, min and max."""
    frames = hold_frames(dataset_root)
    table = {}
    for target in TARGETS:
        for view in VIEWS:
            acc = [probe_accuracy(frames, target, view, held_out_split(frames, seed=s)) for s in seeds]
            table[f"{target}/{view}"] = {"mean": float(np.mean(acc)), "min": float(min(acc)), "max": float(max(acc))}
    return table
