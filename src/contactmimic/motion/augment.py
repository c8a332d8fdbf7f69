"""Trajectory augmentations that break the link between keypoints and contact, so a policy obeys its
contact command instead of inferring contact from where its bodies are asked to go.

Drawn per world at every reset (seeded by the env's generator), composable (a world may get several):

- ``flip``: invert the command of ``flip_pairs`` (body, part) pairs, chosen among the pairs the
  clip ever puts in contact;
- ``mask``: switch off the command for every body on one part (the part is still there);
- ``remove``: the world's props are taken out of its scene (moved 100 m away) and every command is off;
- ``paired``: the world tracks the motion's paired clip (its inflated-geometry variant: nearly the
  same keypoints, no contact) instead of the original;
- ``swap``: the world is commanded the *other* clip's labels: the original's keypoints with the
  variant's (no contact), or the variant's keypoints with the original's contacts;
- ``stand_still``: the world's reference is held at the clip's first frame.

``AugmentCfg(enabled=False)`` (``NO_AUGMENTATION``) is the study's no-augmentation ablation. Every
draw is counted (``AugmentStats``) so a run can log how often each augmentation happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from contactmimic.errors import ConfigError, check

KINDS = ("flip", "mask", "remove", "paired", "swap", "stand_still")
CONDITIONS = ("original-on", "original-off", "inflated-on", "inflated-off")
"""The 4-way evaluation: (keypoints of the original or the inflated clip) x (contact command on or off)."""
PART_OFF = ":"
"""``original-off:PART`` (or ``inflated-off:PART``): the original's contacts commanded except those on
one part (e.g. ``original-off:backrest``: sit, but do not lean). The study's "off" of a seated motion
on hardware reads most plainly this way (lean on the backrest or not), and it asks for a posture the
feet and the seat can hold, where the 4-way "off" asks for a sitting posture without a seat
(docs/results/seated_off/). Training draws it as the ``mask`` augmentation."""
REMOVED_OFFSET = 100.0
"""Metres along x a removed prop is moved (out of reach and out of every distance sensor's range)."""


@dataclass(frozen=True)
class AugmentCfg:
    enabled: bool = True
    """False: no augmentation at all (the study's ablation)."""
    flip: float = 0.15
    flip_pairs: int = 1
    mask: float = 0.1
    mask_touched: bool = False
    """Draw the masked part among the parts the clip puts something on (True) instead of among all of
    the scene's parts (False, the default): on a seated motion with P = 3-5 parts, two of them never
    touched, a part the command could switch off is masked in 0.1 / P of resets only."""
    remove: float = 0.1
    paired: float = 0.3
    """Used only when the task has a paired clip."""
    swap: float = 0.2
    """Used only when the task has a paired clip."""
    stand_still: float = 0.2
    condition: str | None = None
    """Evaluation: every world gets this ``CONDITIONS`` entry instead of random draws (keypoints of
    the original or of the inflated clip; command on = the original's contacts, off = none), and
    every episode starts at the clip's first frame."""

    def __post_init__(self) -> None:
        if self.condition is not None:
            split_condition(self.condition)
        for kind in KINDS:
            p = getattr(self, kind)
            check(0.0 <= p <= 1.0, f"AugmentCfg.{kind} is a probability in [0, 1], got {p}.")
        check(self.flip_pairs >= 1, f"AugmentCfg.flip_pairs must be >= 1, got {self.flip_pairs}.")

    def probability(self, kind: str) -> float:
        return getattr(self, kind) if self.enabled else 0.0


NO_AUGMENTATION = AugmentCfg(enabled=False)


@dataclass
class AugmentDraw:
    """What each of N worlds got."""

    flip: torch.Tensor
    """(N, B, P) bool: command pairs inverted."""
    off: torch.Tensor
    """(N, B, P) bool: command pairs forced off (masking, removal)."""
    removed: torch.Tensor
    """(N,) bool: props out of the scene."""
    stand_still: torch.Tensor
    """(N,) bool: reference held at frame 0."""
    segment: torch.Tensor
    """(N,) long: 0 tracks the original clip, 1 the paired clip."""
    label_segment: torch.Tensor
    """(N,) long: whose labels the command follows."""
    kinds: dict[str, torch.Tensor] = field(default_factory=dict)
    """kind -> (N,) bool: which worlds drew it."""


def split_condition(condition: str) -> tuple[str, str, str | None]:
    """(keypoints, command, part or None) of an evaluation condition: one of ``CONDITIONS``, or
    ``KEYPOINTS-off:PART`` (``PART_OFF``); anything else is a ``ConfigError`` naming the forms."""
    base, sep, part = condition.partition(PART_OFF)
    if base not in CONDITIONS or (sep and (not part or not base.endswith("-off"))):
        raise ConfigError(
            f"AugmentCfg.condition must be one of {CONDITIONS} or original-off:PART / "
            f"inflated-off:PART (one part's contacts off), got {condition!r}."
        )
    keypoints, cmd = base.split("-")
    return keypoints, cmd, part or None


def draw(
    cfg: AugmentCfg,
    n: int,
    active_pairs: torch.Tensor,
    *,
    has_paired: bool,
    generator: torch.Generator,
    part_names: tuple[str, ...] = (),
) -> AugmentDraw:
    """Augmentations of ``n`` worlds; ``active_pairs`` (B, P) bool marks the pairs the clip ever
    puts in contact (flips choose among them; among all pairs if there are none). ``part_names``
    (P,) name the parts, for a condition that switches one part off."""
    b, p = active_pairs.shape
    device = generator.device  # the draws live where the env's tensors do
    if cfg.condition is not None:
        return _condition_draw(cfg.condition, n, b, p, has_paired, device, part_names)

    # one draw for the six coins, kind after kind: the same numbers as a draw per kind (the CPU
    # generator fills a tensor in order), in 2 operations instead of 12 (resets run every step)
    probabilities = torch.tensor(
        [0.0 if kind in ("paired", "swap") and not has_paired else cfg.probability(kind) for kind in KINDS],
        device=device,
    )
    coins = torch.rand((len(KINDS), n), generator=generator, device=device) < probabilities[:, None]
    kinds = dict(zip(KINDS, coins.unbind(0), strict=True))
    flip = torch.zeros(n, b, p, dtype=torch.bool, device=device)
    active = active_pairs.flatten().to(device)
    candidates = torch.nonzero(active if active.any() else torch.ones(b * p, dtype=torch.bool, device=device))
    candidates = candidates.flatten()
    k = min(cfg.flip_pairs, len(candidates))
    for w in torch.nonzero(kinds["flip"]).flatten().tolist():
        chosen = candidates[torch.randperm(len(candidates), generator=generator, device=device)[:k]]
        flip[w].view(-1)[chosen] = True
    off = torch.zeros(n, b, p, dtype=torch.bool, device=device)
    masked = torch.nonzero(kinds["mask"]).flatten()
    if len(masked):
        touched = torch.nonzero(active_pairs.any(dim=0)).flatten().to(device) if cfg.mask_touched else ()
        if len(touched):
            parts = touched[torch.randint(0, len(touched), (len(masked),), generator=generator, device=device)]
        else:
            parts = torch.randint(0, p, (len(masked),), generator=generator, device=device)
        off[masked, :, parts] = True
    off[kinds["remove"]] = True
    segment = kinds["paired"].long()
    label_segment = torch.where(kinds["swap"], 1 - segment, segment)
    return AugmentDraw(
        flip=flip,
        off=off,
        removed=kinds["remove"].clone(),
        stand_still=kinds["stand_still"].clone(),
        segment=segment,
        label_segment=label_segment,
        kinds=kinds,
    )


def _condition_draw(
    condition: str, n: int, b: int, p: int, has_paired: bool, device: torch.device, part_names: tuple[str, ...] = ()
) -> AugmentDraw:
    keypoints, cmd, part = split_condition(condition)
    if keypoints == "inflated" and not has_paired:
        raise ConfigError(f"condition {condition!r} needs the motion's paired (inflated) clip; this task has none.")
    segment = torch.full((n,), int(keypoints == "inflated"), dtype=torch.long, device=device)
    off = torch.full((n, b, p), cmd == "off" and part is None, dtype=torch.bool, device=device)
    if part is not None:
        if part not in part_names:
            raise ConfigError(
                f"condition {condition!r}: no part {part!r} in this motion; its parts: {list(part_names)}."
            )
        off[:, :, part_names.index(part)] = True
    none = torch.zeros(n, dtype=torch.bool, device=device)
    return AugmentDraw(
        flip=torch.zeros(n, b, p, dtype=torch.bool, device=device),
        off=off,
        removed=none,
        stand_still=none.clone(),
        segment=segment,
        label_segment=torch.zeros(n, dtype=torch.long, device=device),
        kinds={kind: none.clone() for kind in KINDS},
    )


def command(labels: torch.Tensor, frame: torch.Tensor, flip: torch.Tensor, off: torch.Tensor) -> torch.Tensor:
    """(N, B, P) the command: ``labels[frame]`` (labels (F, B, P); frame (N,)) with flipped pairs
    inverted and forced-off pairs cleared."""
    return (labels[frame] ^ flip) & ~off


@dataclass
class AugmentStats:
    """Counts of drawn augmentations over all resets (for logs)."""

    resets: int = 0
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(KINDS, 0))

    def add(self, d: AugmentDraw) -> None:
        self.resets += int(d.removed.numel())
        if d.kinds:
            for kind, count in zip(d.kinds, torch.stack(list(d.kinds.values())).sum(dim=1).tolist(), strict=True):
                self.counts[kind] += count

    def fractions(self) -> dict[str, float]:
        return {k: v / max(self.resets, 1) for k, v in self.counts.items()}
