"""Training data and training loop of ACT on a visual-tactile dataset.

``ChunkData`` loads the chosen episodes into memory (images resized once to the model's input size,
states and actions normalized with the training split's mean and std) and serves batches of
(state_t, images_t, tactile_t, actions_t..t+K-1) with the chunk padded past an episode's end and a
mask of its valid steps. ``split_episodes`` makes the study's episode-level 80 / 20 split per task.
``train_act`` runs AdamW on the ACT loss and evaluates the held-out action MAE (raw and normalized
units, against predicting the training mean action) at a fixed interval.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from contactmimic.errors import ConfigError, check
from contactmimic.tactile.act import ACTConfig, ACTPolicy

log = logging.getLogger(__name__)
TACTILE = ("observation.tactile.left", "observation.tactile.right")


def split_episodes(dataset, train_fraction: float = 0.8, seed: int = 0) -> tuple[list[int], list[int]]:
    """Per task, a seeded shuffle of its episodes, the first ``train_fraction`` for training and the
    rest (at least one) for evaluation."""
    check(0 < train_fraction < 1, f"train_fraction must be in (0, 1), got {train_fraction}.")
    rng = np.random.default_rng(seed)
    by_task: dict[str, list[int]] = {}
    for i, row in enumerate(dataset.episodes):
        by_task.setdefault(row["tasks"][0], []).append(i)
    train, test = [], []
    for task, episodes in by_task.items():
        if len(episodes) < 2:
            raise ConfigError(f"task {task!r} has {len(episodes)} episode; an episode-level split needs at least 2.")
        order = list(rng.permutation(episodes))
        n_train = min(max(1, round(train_fraction * len(order))), len(order) - 1)
        train += order[:n_train]
        test += order[n_train:]
    return sorted(int(i) for i in train), sorted(int(i) for i in test)


@dataclass
class Normalizer:
    mean: torch.Tensor
    std: torch.Tensor

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inverse(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean


class ChunkData:
    """Frames of ``episodes`` of ``dataset`` as tensors, for chunk size ``chunk``."""

    def __init__(
        self,
        dataset,
        episodes: list[int],
        cfg: ACTConfig,
        *,
        state_norm: Normalizer | None = None,
        action_norm: Normalizer | None = None,
    ) -> None:
        check(len(episodes) > 0, "ChunkData needs at least one episode.")
        features = dataset.info["features"]
        cams = [k for k, f in features.items() if f["dtype"] == "video"]
        if cfg.num_cameras != len(cams):
            raise ConfigError(f"ACT is configured for {cfg.num_cameras} camera(s); the dataset has {cams}.")
        missing = [k for k in ("observation.state", "action", *TACTILE) if k not in features]
        if (missing and cfg.tactile != "none") or any(k in missing for k in ("observation.state", "action")):
            raise ConfigError(f"the dataset lacks features {missing} that ACT needs.")
        states, actions, tactile, images, starts, tasks = [], [], [], [], [], []
        for e in episodes:
            data = dataset.episode(e, videos=bool(cams))
            t = len(data["action"])
            cfg.check_episode_length(t)
            starts.append(sum(len(a) for a in actions))
            states.append(torch.from_numpy(data["observation.state"].astype(np.float32)))
            actions.append(torch.from_numpy(data["action"].astype(np.float32)))
            if cfg.tactile != "none":
                tactile.append(torch.from_numpy(np.concatenate([data[k] for k in TACTILE], axis=1).astype(np.int32)))
            if cams:
                views = torch.stack([torch.from_numpy(data[k]) for k in cams], dim=1)  # (T, V, H, W, 3) uint8
                views = views.permute(0, 1, 4, 2, 3).flatten(0, 1).float() / 255.0
                views = F.interpolate(views, size=cfg.image_size, mode="bilinear", align_corners=False)
                images.append((views.view(t, len(cams), 3, *cfg.image_size) * 255).to(torch.uint8))
            tasks += [dataset.episodes[e]["tasks"][0]] * t
        self.cfg = cfg
        self.episode_of = torch.cat([torch.full((len(a),), i) for i, a in enumerate(actions)])
        self.starts = torch.tensor(starts)
        self.lengths = torch.tensor([len(a) for a in actions])
        raw_state, raw_action = torch.cat(states), torch.cat(actions)
        self.state_norm = state_norm or Normalizer(raw_state.mean(0), raw_state.std(0).clamp(min=1e-3))
        self.action_norm = action_norm or Normalizer(raw_action.mean(0), raw_action.std(0).clamp(min=1e-3))
        self.state, self.action, self.raw_action = self.state_norm(raw_state), self.action_norm(raw_action), raw_action
        self.tactile = torch.cat(tactile) if tactile else None
        self.images = torch.cat(images) if images else None
        self.tasks = tasks
        self.num_frames = len(raw_action)

    def batch(self, index: torch.Tensor) -> dict[str, torch.Tensor]:
        """Inputs at frames ``index`` and their (B, K, A) normalized action chunks with a valid mask."""
        k = self.cfg.chunk_size
        ep = self.episode_of[index]
        end = self.starts[ep] + self.lengths[ep]  # one past each frame's episode end
        steps = index[:, None] + torch.arange(k)[None, :]
        valid = steps < end[:, None]
        steps = torch.minimum(steps, end[:, None] - 1)  # pad with the episode's last action
        out = {
            "state": self.state[index],
            "actions": self.action[steps],
            "valid": valid,
            "raw_actions": self.raw_action[steps],
        }
        if self.tactile is not None:
            out["tactile"] = self.tactile[index]
        if self.images is not None:
            out["images"] = self.images[index].float() / 255.0
        return out


def _inputs(batch: dict) -> dict:
    return {k: batch[k] for k in ("state", "images", "tactile") if k in batch}


@torch.no_grad()
def evaluate_mae(policy: ACTPolicy, data: ChunkData, batch_size: int = 64) -> dict[str, float]:
    """Held-out action MAE over every frame's full chunk (valid steps): raw units, normalized units,
    and the same for predicting the training mean action."""
    policy.eval()
    raw_err = norm_err = base_raw = base_norm = count = 0.0
    mean_raw = data.action_norm.mean
    for start in range(0, data.num_frames, batch_size):
        index = torch.arange(start, min(start + batch_size, data.num_frames))
        batch = data.batch(index)
        pred, _, _ = policy(**_inputs(batch))
        valid = batch["valid"].unsqueeze(-1).float()
        raw_pred = data.action_norm.inverse(pred)
        n = valid.sum() * pred.shape[-1]
        raw_err += float(((raw_pred - batch["raw_actions"]).abs() * valid).sum())
        norm_err += float(((pred - batch["actions"]).abs() * valid).sum())
        base_raw += float(((mean_raw - batch["raw_actions"]).abs() * valid).sum())
        base_norm += float((batch["actions"].abs() * valid).sum())  # the mean action is 0 in normalized units
        count += float(n)
    policy.train()
    return {
        "mae": raw_err / count,
        "mae_normalized": norm_err / count,
        "mean_action_mae": base_raw / count,
        "mean_action_mae_normalized": base_norm / count,
    }


def train_act(
    cfg: ACTConfig,
    train: ChunkData,
    test: ChunkData,
    *,
    steps: int,
    batch_size: int = 16,
    lr: float = 1e-4,
    eval_every: int | None = None,
    seed: int = 0,
) -> tuple[ACTPolicy, list[dict]]:
    """AdamW on the ACT loss; returns the policy and the curve (train loss, test MAE at each evaluation)."""
    check(steps >= 1 and batch_size >= 1, "train_act needs steps >= 1 and batch_size >= 1.")
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    policy = ACTPolicy(cfg)
    opt = torch.optim.AdamW(policy.parameters(), lr=lr, weight_decay=1e-4)
    eval_every = eval_every or steps
    curve, losses, start = [], [], time.perf_counter()
    for step in range(1, steps + 1):
        batch = train.batch(torch.randint(0, train.num_frames, (batch_size,), generator=gen))
        out = policy.loss(actions=batch["actions"], valid=batch["valid"], **_inputs(batch))
        opt.zero_grad()
        out["loss"].backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        opt.step()
        losses.append(float(out["l1"].detach()))
        if step % eval_every == 0 or step == steps:
            point = {
                "step": step,
                "train_l1": float(np.mean(losses[-eval_every:])),
                "steps_per_s": step / (time.perf_counter() - start),
            } | evaluate_mae(policy, test)
            curve.append(point)
            log.info("ACT step %d: %s", step, point)
    return policy, curve
