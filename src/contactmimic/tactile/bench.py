"""``contactmimic bench act DATASET``: the dataset study's benchmark, ACT-Dense (all 2,124 taxels)
against ACT-Sparse (42 pooled values), on an episode-level 80 / 20 split per task, over seeds.

For each input (dense, sparse) and seed: train ACT (``act_train.train_act``) evaluating the held-out
action MAE every ``eval_every`` steps; at the end, MAE per task and overall (raw and normalized
units, with the mean-action baseline), and the tactile embeddings of the held-out frames (the
backbone's pooled features of the tactile view) projected with t-SNE (scikit-learn) and scored by
silhouette by task and by pressure level, so "clearer clustering" is a number, and read by linear
probes of pressure and of task fitted on the training episodes' embeddings (held-out accuracy).
Each fusion in ``fusions`` (touch as an image view, or as one token) runs beside the others. Each
(variant, seed) run is saved atomically under ``runs/`` as it finishes; the same command run again
skips finished runs, so an interrupted benchmark continues where it stopped. Means over seeds
with 95 % CIs (t distribution). Writes ``results.json``, ``report.md`` and plots (training curves,
t-SNE maps) into the output directory.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from contactmimic.atomic import replacing, write_json
from contactmimic.errors import check
from contactmimic.tactile.act import ACTConfig, ACTPolicy
from contactmimic.tactile.act_train import ChunkData, split_episodes, train_act

log = logging.getLogger(__name__)
INPUTS = ("dense", "sparse")
FUSIONS = ("image", "token")
SUMMARY_KEYS = ("mae", "mae_normalized", "mean_action_mae", "steps_per_s")
PROBE_KEYS = ("silhouette_task", "silhouette_pressure", "probe_pressure", "probe_task")


@dataclass(frozen=True)
class ActBenchCfg:
    steps: int = 1000
    eval_every: int = 250
    batch_size: int = 16
    lr: float = 3e-4
    seeds: tuple[int, ...] = (0, 1, 2)
    train_fraction: float = 0.8
    image_size: tuple[int, int] = (64, 96)
    chunk_size: int = 8
    d_model: int = 64
    backbone_width: int = 8
    fusions: tuple[str, ...] = ("image",)
    """How touch enters ACT, each run beside the others: ``image`` (an extra view through the
    backbone) and/or ``token`` (one transformer token)."""

    def __post_init__(self) -> None:
        check(self.steps >= 1 and 1 <= self.eval_every <= self.steps, "ActBenchCfg needs 1 <= eval_every <= steps.")
        check(len(self.seeds) >= 1, "ActBenchCfg needs at least one seed.")
        check(
            len(self.fusions) >= 1 and all(f in FUSIONS for f in self.fusions),
            f"ActBenchCfg.fusions must name some of {FUSIONS}, got {self.fusions!r}.",
        )

    @property
    def variants(self) -> list[tuple[str, str, str]]:
        """(variant name, input, fusion): ``dense``/``sparse`` for image fusion, ``*_token`` for token."""
        return [
            (name if fusion == "image" else f"{name}_token", name, fusion) for fusion in self.fusions for name in INPUTS
        ]


CPU_CONFIG = ActBenchCfg()
"""Small images, a narrow model, a thousand steps: minutes on 2 CPU cores."""
STUDY_CONFIG = ActBenchCfg(
    steps=100_000,
    eval_every=20_000,
    batch_size=8,
    lr=1e-5,
    image_size=(480, 848),
    chunk_size=100,
    d_model=512,
    backbone_width=64,
)
"""The study's configuration (848 x 480 inputs, chunk 100, 100K steps, evaluation every 20K): a GPU run."""


def _ci95(values: list[float]) -> dict:
    """``{"mean", "ci95": [low, high]}`` over seeds (t distribution); no interval from one seed."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return {"mean": float(v.mean()), "ci95": None}
    from scipy import stats

    half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return {"mean": float(v.mean()), "ci95": [float(v.mean() - half), float(v.mean() + half)]}


def linear_probe(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, test_y: np.ndarray) -> float:
    """Held-out accuracy of a logistic regression (standardized inputs) fitted on the training
    episodes' embeddings: how linearly an embedding carries a label."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    model = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=3000))
    model.fit(train_x, train_y)
    return float((model.predict(test_x) == test_y).mean())


@torch.no_grad()
def tactile_embeddings(policy: ACTPolicy, data: ChunkData) -> np.ndarray:
    """(frames, d_model) the backbone's spatially pooled features of the tactile view (image fusion)
    or the tactile token (token fusion)."""
    policy.eval()
    out = []
    for start in range(0, data.num_frames, 64):
        index = torch.arange(start, min(start + 64, data.num_frames))
        raw = data.tactile[index]
        if policy.cfg.tactile == "image":
            feats = policy.feature_proj(policy.backbone(policy.tactile_image(raw)))
            out.append(feats.mean(dim=(2, 3)))
        else:
            x = policy.tactile_image.pooled(raw) if policy.cfg.sparse else raw.float() / 4095.0
            out.append(policy.tactile_proj(x))
    policy.train()
    return torch.cat(out).numpy()


def _per_task_mae(policy: ACTPolicy, data: ChunkData) -> dict[str, float]:
    from contactmimic.tactile.act_train import evaluate_mae

    tasks = np.asarray(data.tasks)
    out = {}
    for task in sorted(set(data.tasks)):
        frames = torch.from_numpy(np.flatnonzero(tasks == task))
        sub = _Subset(data, frames)
        out[task] = evaluate_mae(policy, sub)["mae"]
    return out


class _Subset:
    """The frames ``index`` of a ChunkData, with the same batching (for per-task evaluation)."""

    def __init__(self, data: ChunkData, index: torch.Tensor) -> None:
        self._data, self._index = data, index
        self.num_frames, self.action_norm = len(index), data.action_norm

    def batch(self, rows: torch.Tensor) -> dict:
        return self._data.batch(self._index[rows])


def run_act_bench(dataset_root: str | Path, out: str | Path, cfg: ActBenchCfg = CPU_CONFIG) -> dict:
    from sklearn.manifold import TSNE
    from sklearn.metrics import silhouette_score

    from contactmimic.tactile.dataset import Dataset

    ds = Dataset.open(dataset_root)
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    features = ds.info["features"]
    cams = [k for k, f in features.items() if f["dtype"] == "video"]
    state_dim, action_dim = features["observation.state"]["shape"][0], features["action"]["shape"][0]
    check(
        cams or "token" not in cfg.fusions,
        f"bench act: token fusion needs a camera view and {dataset_root} has no video features; use fusions "
        "('image',) or a dataset synthesized with rendering.",
    )
    runs = []
    for seed in cfg.seeds:
        train_ids, test_ids = split_episodes(ds, cfg.train_fraction, seed=seed)
        for variant, name, fusion in cfg.variants:
            done = out / "runs" / f"{variant}_s{seed}.json"
            if done.is_file() and (out / f"tsne_{variant}_s{seed}.npz").is_file():
                runs.append(json.loads(done.read_text()))  # finished by an earlier, interrupted call
                continue
            act_cfg = ACTConfig(
                state_dim=state_dim,
                action_dim=action_dim,
                num_cameras=len(cams),
                image_size=cfg.image_size,
                chunk_size=cfg.chunk_size,
                d_model=cfg.d_model,
                n_heads=4,
                backbone_width=cfg.backbone_width,
                tactile=fusion,
                sparse=name == "sparse",
            )
            train = ChunkData(ds, train_ids, act_cfg)
            test = ChunkData(ds, test_ids, act_cfg, state_norm=train.state_norm, action_norm=train.action_norm)
            policy, curve = train_act(
                act_cfg,
                train,
                test,
                steps=cfg.steps,
                batch_size=cfg.batch_size,
                lr=cfg.lr,
                eval_every=cfg.eval_every,
                seed=seed,
            )
            emb, train_emb = tactile_embeddings(policy, test), tactile_embeddings(policy, train)
            xy = TSNE(
                n_components=2, perplexity=min(30.0, (len(emb) - 1) / 3), random_state=seed, init="pca"
            ).fit_transform(emb)
            tasks, train_tasks = np.asarray(test.tasks), np.asarray(train.tasks)
            pressure = np.asarray([t.split()[-1] for t in test.tasks])
            train_pressure = np.asarray([t.split()[-1] for t in train.tasks])
            run = {
                "variant": variant,
                "input": name,
                "fusion": fusion,
                "seed": seed,
                "train_episodes": train_ids,
                "test_episodes": test_ids,
                "curve": curve,
                "final": curve[-1],
                "mae_by_task": _per_task_mae(policy, test),
                "silhouette_task": float(silhouette_score(xy, tasks)),
                "silhouette_pressure": float(silhouette_score(xy, pressure)),
                "probe_pressure": linear_probe(train_emb, train_pressure, emb, pressure),
                "probe_task": linear_probe(train_emb, train_tasks, emb, tasks),
            }
            with replacing(out / f"tsne_{variant}_s{seed}.npz") as tmp, open(tmp, "wb") as f:
                np.savez(f, xy=xy, tasks=tasks, pressure=pressure)
            write_json(run, done)  # atomic: a rerun of the same command skips this run
            runs.append(run)
            log.info(
                "ACT %s seed %d: mae %.4f (mean action %.4f), silhouette task %.3f pressure %.3f, probe "
                "pressure %.3f task %.3f",
                variant,
                seed,
                run["final"]["mae"],
                run["final"]["mean_action_mae"],
                run["silhouette_task"],
                run["silhouette_pressure"],
                run["probe_pressure"],
                run["probe_task"],
            )
    summary = {}
    for variant, _, _ in cfg.variants:
        mine = [r for r in runs if r["variant"] == variant]
        summary[variant] = {key: _ci95([r["final"][key] for r in mine]) for key in SUMMARY_KEYS}
        summary[variant] |= {key: _ci95([r[key] for r in mine]) for key in PROBE_KEYS}
        tasks = sorted(mine[0]["mae_by_task"])
        summary[variant]["mae_by_task"] = {t: _ci95([r["mae_by_task"][t] for r in mine]) for t in tasks}
    result = {
        "benchmark": "act",
        "dataset": str(dataset_root),
        "episodes": len(ds.episodes),
        "frames": ds.info["total_frames"],
        "cameras": cams,
        "config": asdict(cfg),
        "summary": summary,
        "runs": runs,
    }
    write_json(result, out / "results.json")
    _plots(result, out)
    with replacing(out / "report.md") as tmp:
        Path(tmp).write_text(render_report(result))
    return result


def _plots(result: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    variants = list(result["summary"])
    for run in result["runs"]:
        steps = [p["step"] for p in run["curve"]]
        ax.plot(
            steps,
            [p["mae"] for p in run["curve"]],
            color=f"C{variants.index(run['variant'])}",
            alpha=0.8,
            label=f"{run['variant']} (seed {run['seed']})",
        )
    base = np.mean([r["final"]["mean_action_mae"] for r in result["runs"]])
    ax.axhline(base, color="grey", linestyle="--", label="mean action")
    ax.set_xlabel("training step")
    ax.set_ylabel("held-out action MAE (raw units)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=100)
    plt.close(fig)
    seed = result["runs"][0]["seed"]
    fig, axes = plt.subplots(2, len(variants), figsize=(4.5 * len(variants), 8), squeeze=False)
    for col, name in enumerate(variants):
        data = np.load(out / f"tsne_{name}_s{seed}.npz")
        for row, key in enumerate(("tasks", "pressure")):
            ax = axes[row, col]
            for i, label in enumerate(sorted(set(data[key]))):
                sel = data[key] == label
                ax.scatter(data["xy"][sel, 0], data["xy"][sel, 1], s=6, color=f"C{i}", label=label)
            ax.set_title(f"ACT-{name}: by {'task' if key == 'tasks' else 'pressure'}", fontsize=9)
            ax.legend(fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(out / "tsne.png", dpi=100)
    plt.close(fig)


def render_report(result: dict) -> str:
    def fmt(v):
        ci = v["ci95"]
        return f"{v['mean']:.4f}" if ci is None else f"{v['mean']:.4f} [{ci[0]:.4f}, {ci[1]:.4f}]"

    s = result["summary"]
    seeds = result["config"]["seeds"]
    lines = [
        f"# ACT benchmark: dense versus sparse touch ({result['episodes']} episodes, {result['frames']} frames, "
        f"seeds {seeds})",
        "",
        "Means over seeds with 95 % CIs (t distribution). MAE: held-out action mean absolute error over every "
        "frame's full chunk (raw action units); silhouette of the t-SNE map of the held-out frames' tactile "
        "embeddings, by task and by pressure level (higher = clearer clusters); probe: held-out accuracy of a "
        "logistic regression on the tactile embedding, fitted on the training episodes (chance: 0.5 for "
        "pressure, 0.25 for task). Variants: `dense`/`sparse` fuse touch as an image view, `*_token` as one "
        "token.",
        "",
        "| variant | MAE | MAE (normalized) | mean-action MAE | silhouette by task | silhouette by pressure | "
        "probe pressure | probe task | train steps/s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in s.items():
        lines.append(
            f"| ACT-{name} | {fmt(r['mae'])} | {fmt(r['mae_normalized'])} | "
            f"{fmt(r['mean_action_mae'])} | {fmt(r['silhouette_task'])} | {fmt(r['silhouette_pressure'])} | "
            f"{fmt(r['probe_pressure'])} | {fmt(r['probe_task'])} | {r['steps_per_s']['mean']:.1f} |"
        )
    names = list(s)
    lines += [
        "",
        "MAE by task:",
        "",
        "| task | " + " | ".join(f"ACT-{n}" for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for task in s[names[0]]["mae_by_task"]:
        lines.append(f"| {task} | " + " | ".join(fmt(s[n]["mae_by_task"][task]) for n in names) + " |")
    lines += [
        "",
        "![held-out MAE during training](curves.png)",
        "",
        "![t-SNE of tactile embeddings](tsne.png)",
        "",
        f"Configuration: `{json.dumps(result['config'])}`.",
    ]
    return "\n".join(lines) + "\n"
