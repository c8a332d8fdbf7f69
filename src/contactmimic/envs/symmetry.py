"""Mirror symmetry of an env's observations and actions: what PPO's symmetry data augmentation needs.

A left-right mirror of a robot's state is a *signed permutation* of every observation and action column:
left and right joints (and bodies, and contact bodies) swap, and a value changes sign where the mirror
plane reverses it (a roll or yaw angle, the lateral component of a vector, the roll and yaw components of
an angular velocity). rsl_rl's ``Symmetry`` extension (Mittal et al., ICRA 2024) appends the mirrored
samples to every minibatch, so each transition also teaches the mirrored one: twice the samples per env
step for a task whose physics is symmetric.

A task declares the mirror of each observation term by name (``MirrorCfg.terms``, each a function of the
env and the term's width, since some widths, e.g. the contact command's, depend on the scene); the env
composes the per-group permutations from its observation layout. Written here rather than taken from a
library: rsl_rl leaves the mirror function to the task (its examples are per robot and per task), and
mjlab's tracking task ships none.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch

from contactmimic.errors import ConfigError, check


@dataclass(frozen=True)
class SignedPermutation:
    """Column ``i`` of the mirrored value is ``sign[i] * x[..., index[i]]``."""

    index: tuple[int, ...]
    sign: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.index)
        check(
            len(self.sign) == n, f"a signed permutation needs one sign per column: {n} columns, {len(self.sign)} signs."
        )
        check(sorted(self.index) == list(range(n)), f"index must be a permutation of 0..{n - 1}, got {self.index}.")
        check(all(s in (1.0, -1.0) for s in self.sign), f"signs must be +1 or -1, got {self.sign}.")

    @property
    def width(self) -> int:
        return len(self.index)

    def apply(self, x: torch.Tensor) -> torch.Tensor:
        """The mirror of ``x`` (..., width)."""
        check(x.shape[-1] == self.width, f"the mirror covers {self.width} columns; the value has {x.shape[-1]}.")
        index = torch.as_tensor(self.index, device=x.device)
        return x.index_select(-1, index) * torch.as_tensor(self.sign, dtype=x.dtype, device=x.device)

    @staticmethod
    def signs(sign: Sequence[float]) -> SignedPermutation:
        """No columns swapped, these signs (a vector's (1, -1, 1), say)."""
        return SignedPermutation(tuple(range(len(sign))), tuple(float(s) for s in sign))

    @staticmethod
    def concat(parts: Sequence[SignedPermutation]) -> SignedPermutation:
        """The parts side by side, each acting on its own columns."""
        index: list[int] = []
        sign: list[float] = []
        offset = 0
        for part in parts:
            index += [offset + i for i in part.index]
            sign += list(part.sign)
            offset += part.width
        return SignedPermutation(tuple(index), tuple(sign))

    def blocks(self, block_index: Sequence[int]) -> SignedPermutation:
        """This permutation applied within each of ``len(block_index)`` consecutive blocks, block ``b`` of
        the result taken from block ``block_index[b]`` (bodies that swap, each with its own columns)."""
        w = self.width
        index = [block_index[b] * w + i for b in range(len(block_index)) for i in self.index]
        return SignedPermutation(tuple(index), self.sign * len(block_index))


TermMirror = Callable[[Any, int], SignedPermutation]
"""(env, the term's width) -> the term's mirror."""


@dataclass(frozen=True)
class MirrorCfg:
    """A task's left-right mirror: of its actions, and of each observation term by name."""

    actions: SignedPermutation
    terms: Mapping[str, TermMirror]


class EnvMirror:
    """An env's mirror of each observation group and of its actions, built from its observation layout."""

    def __init__(self, env: Any, cfg: MirrorCfg) -> None:
        check(
            cfg.actions.width == env.num_actions,
            f"the mirror's actions cover {cfg.actions.width} columns; the env has {env.num_actions} actions.",
        )
        self.actions = cfg.actions
        self.groups: dict[str, SignedPermutation] = {}
        for group, layout in env.observation_manager.layout.items():
            parts = []
            for name, width in layout:
                if name not in cfg.terms:
                    raise ConfigError(
                        f"symmetry: the observation term {name!r} of group {group!r} has no mirror; "
                        f"terms with one: {sorted(cfg.terms)}."
                    )
                part = cfg.terms[name](env, width)
                check(
                    part.width == width,
                    f"symmetry: the mirror of {name!r} covers {part.width} columns, the term {width}.",
                )
                parts.append(part)
            self.groups[group] = SignedPermutation.concat(parts)

    def observations(self, group: str, x: torch.Tensor) -> torch.Tensor:
        """The mirror of ``group``'s observation (N, D) or (N, K, D)."""
        if group not in self.groups:
            raise ConfigError(f"symmetry: no observation group {group!r}; groups: {sorted(self.groups)}.")
        return self.groups[group].apply(x)
