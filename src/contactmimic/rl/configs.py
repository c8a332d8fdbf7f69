"""Training configs of every method of the DragMesh-2 comparison, as rsl_rl runner dicts.

All methods share the PPO settings, the state encoder, the heads, the critic (privileged state, no
history encoder) and the budget; they differ only in the actor's history encoder and in whether
PICA's losses are on:

| method        | history encoder | PICA aux + bound |
|---------------|-----------------|------------------|
| pica          | gla             | yes              |
| state_only    | none            | no               |
| flat_history  | flat            | no               |
| gru           | gru             | no               |
| transformer   | transformer     | no               |
| gla_no_pica   | gla             | no               |
| pica_no_gla   | flat (MLP)      | yes              |

Reference budget: 64 worlds, 32 steps per iteration, 150 iterations, lr 3e-4, adaptive KL.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from contactmimic.errors import check, unknown_name

MODEL = "contactmimic.rl.models:HistoryModel"
SCHEDULES = ("adaptive", "fixed")
METHODS: dict[str, tuple[str, bool]] = {
    "pica": ("gla", True),
    "state_only": ("none", False),
    "flat_history": ("flat", False),
    "gru": ("gru", False),
    "transformer": ("transformer", False),
    "gla_no_pica": ("gla", False),
    "pica_no_gla": ("flat", True),
}


@dataclass(frozen=True)
class TrainCfg:
    """What `contactmimic train` varies; everything else is the shared recipe below."""

    method: str = "pica"
    """Which history encoder and whether PICA's losses are on (the table above)."""
    iterations: int = 150
    """PPO iterations of the run (a resumed run continues up to this count)."""
    num_steps_per_env: int = 32
    """Environment steps per world collected before each PPO update."""
    learning_rate: float = 3e-4
    """Adam's learning rate (the start of the adaptive schedule, or the fixed one)."""
    seed: int = 0
    save_interval: int = 25
    """Iterations between checkpoints (the last iteration is always saved)."""
    fixed_std: float | None = math.exp(-2.0)
    """Gaussian actor with this fixed standard deviation (the reference: log sigma = -2); None learns it."""
    pica: dict = field(default_factory=dict)
    """Overrides of ``PicaCfg`` (weight, warm-up, bound, mode)."""
    hidden_dims: tuple[int, ...] = (256, 128)
    """The head's hidden layers (after the state encoder and the history encoder)."""
    state_dims: tuple[int, ...] = (256,)
    """Hidden layers of the state encoder, before its output of ``state_feature_dim``."""
    state_feature_dim: int = 128
    num_learning_epochs: int = 5
    """Passes over each rollout per update."""
    num_mini_batches: int = 4
    """Minibatches each pass splits the rollout into (num_envs x num_steps_per_env samples)."""
    entropy_coef: float = 0.0
    init_std: float = 1.0
    """Initial standard deviation of a learned Gaussian (``fixed_std=None``)."""
    max_std: float | None = None
    """Upper bound of a learned Gaussian's standard deviation (rsl_rl's ``std_range`` clamp); None: unbounded.
    A collapsing policy's std can run away (a keypoint-only seed's went 0.43 -> 1.56)."""
    schedule: str = "adaptive"
    """'adaptive' (rsl_rl: the rate /1.5 when a minibatch's KL > 2 desired_kl, x1.5 when < desired_kl / 2,
    within [1e-5, 1e-2]) or 'fixed'."""
    desired_kl: float = 0.01
    critic_encoder: str = "none"
    """The critic's history encoder, the same for every method: its ``critic`` group holds privileged
    state (the true damping, contact forces), so it needs no history to estimate values. ``shared``:
    the critic reads the history through the actor's encoder (one trunk; state-only has none, so it
    keeps ``none``)."""
    output_init_scale: float | None = None
    """Scale of the actor head's last-layer weights at initialization (bias 0): small values start the
    mean action near 0. None keeps rsl_rl's initialization."""
    symmetry: bool = False
    """rsl_rl's symmetry data augmentation: every minibatch also holds its transitions' left-right mirrors
    (``rl.symmetry``, from the task's ``EnvCfg.mirror``), twice the samples per env step. Off by default:
    the recipes were chosen without it."""
    mirror_loss: float = 0.0
    """With ``symmetry``: the weight of rsl_rl's mirror loss, the mean squared gap between the actor's mean
    action on a mirrored observation and the mirror of its action on the original. rsl_rl credits a
    mirrored sample with the *original's* old log-probability, so once the policy drifts from its mirror by
    more than its std the mirrored samples' ratios vanish and they teach nothing (measured: at std 0.3 the
    augmentation alone left the policy further from its mirror than one trained without it,
    docs/results/lead_in/); this term keeps the policy near its mirror, where the credit is right."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise unknown_name("method", self.method, METHODS)
        check(self.iterations >= 1, f"iterations must be >= 1, got {self.iterations}.")
        check(self.num_steps_per_env >= 1, f"num_steps_per_env must be >= 1, got {self.num_steps_per_env}.")
        check(self.learning_rate > 0, f"learning_rate must be > 0, got {self.learning_rate}.")
        check(self.save_interval >= 1, f"save_interval must be >= 1, got {self.save_interval}.")
        check(self.fixed_std is None or self.fixed_std > 0, f"fixed_std must be > 0, got {self.fixed_std}.")
        check(self.init_std > 0, f"init_std must be > 0, got {self.init_std}.")
        check(
            self.max_std is None or self.max_std >= self.init_std,
            f"max_std must be >= init_std ({self.init_std}), got {self.max_std}.",
        )
        check(self.schedule in SCHEDULES, f"schedule must be one of {SCHEDULES}, got {self.schedule!r}.")
        check(self.desired_kl > 0, f"desired_kl must be > 0, got {self.desired_kl}.")
        check(
            self.num_mini_batches >= 1 and self.num_learning_epochs >= 1,
            "num_mini_batches and num_learning_epochs must be >= 1.",
        )
        check(
            self.critic_encoder in ("none", "shared"),
            f"critic_encoder must be 'none' or 'shared', got {self.critic_encoder!r}.",
        )
        check(self.mirror_loss >= 0, f"mirror_loss must be >= 0, got {self.mirror_loss}.")
        check(self.mirror_loss == 0 or self.symmetry, "mirror_loss needs symmetry (--symmetry).")
        check(
            self.output_init_scale is None or self.output_init_scale > 0,
            f"output_init_scale must be > 0, got {self.output_init_scale}.",
        )


def runner_cfg(cfg: TrainCfg, *, obs_groups: dict[str, list[str]] | None = None) -> dict:
    """The rsl_rl ``OnPolicyRunner`` train config of ``cfg``."""
    encoder, use_pica = METHODS[cfg.method]
    if cfg.fixed_std is None:
        distribution = {"class_name": "GaussianDistribution", "init_std": cfg.init_std, "std_type": "scalar"}
        if cfg.max_std is not None:
            distribution["std_range"] = (1e-6, cfg.max_std)
    else:
        distribution = {"class_name": "GaussianDistribution", "init_std": cfg.fixed_std, "learn_std": False}
    dims = {
        "hidden_dims": list(cfg.hidden_dims),
        "state_dims": list(cfg.state_dims),
        "state_feature_dim": cfg.state_feature_dim,
    }
    actor = {
        "class_name": MODEL,
        **dims,
        "activation": "elu",
        "obs_normalization": True,
        "encoder": encoder,
        "distribution_cfg": distribution,
        "aux_outputs": 4 if use_pica else 0,
        "output_init_scale": cfg.output_init_scale,
    }
    shared = cfg.critic_encoder == "shared" and encoder != "none"
    critic = {
        "class_name": MODEL,
        **dims,
        "activation": "elu",
        "obs_normalization": True,
        "encoder": encoder if shared else "none",
    }
    algorithm = {
        "class_name": "contactmimic.rl.pica:PicaPPO" if use_pica else "contactmimic.rl.ppo:ContactPPO",
        "share_history_encoder": shared,
        "learning_rate": cfg.learning_rate,
        "schedule": cfg.schedule,
        "desired_kl": cfg.desired_kl,
        "num_learning_epochs": cfg.num_learning_epochs,
        "num_mini_batches": cfg.num_mini_batches,
        "clip_param": 0.2,
        "gamma": 0.99,
        "lam": 0.95,
        "value_loss_coef": 1.0,
        "entropy_coef": cfg.entropy_coef,
        "max_grad_norm": 1.0,
    }
    if use_pica:
        algorithm["pica_cfg"] = dict(cfg.pica)
    if cfg.symmetry:
        algorithm["symmetry_cfg"] = {
            "use_data_augmentation": True,
            "use_mirror_loss": cfg.mirror_loss > 0,
            "mirror_loss_coeff": cfg.mirror_loss,
            "data_augmentation_func": "contactmimic.rl.symmetry:augment",
        }
    return copy.deepcopy(
        {
            "num_steps_per_env": cfg.num_steps_per_env,
            "save_interval": cfg.save_interval,
            "obs_groups": obs_groups or {"actor": ["actor", "history"], "critic": ["critic", "history"]},
            "actor": actor,
            "critic": critic,
            "algorithm": algorithm,
            "logger": "tensorboard",
            "check_for_nan": True,
            "seed": cfg.seed,
            "method": cfg.method,
        }
    )
