"""Training recipes: the PPO settings each task trains with, registered with the task (as mjlab
registers a task's env config and RL config together). A recipe is a ``TrainCfg`` factory; the
CLI's flags and ``runs.train.train``'s caller override its fields.

- ``hand_recipe``: the DragMesh-2 reference's settings (docs/learning.md): lr 3e-4 adaptive at
  desired KL 0.01, 1 full-batch minibatch x 5 epochs, fixed sigma e^-2, shared actor-critic trunk.
- ``tracking_recipe``: mjlab's G1 motion-tracking PPO (rsl_rl): a learned Gaussian from sigma 1.0,
  entropy 0.005, 5 epochs x 4 minibatches, gamma 0.99, lambda 0.95, clip 0.2, an ELU MLP of
  512-256-128 for actor and critic (here: the state encoder's 512 -> 256 and a head of 128), 24 steps
  per env and iteration. One deviation, chosen from curves (docs/humanoid.md): a fixed learning rate
  of 3e-4 instead of mjlab's adaptive schedule from 1e-3, which at our 64 worlds sits at rsl_rl's
  1e-5 floor from the first iteration (Adam's steps alone give a KL above twice the desired 0.01);
  and since 2026-12-19 a learned std from 0.3 instead of 1.0 (docs/results/tracking_recipe/: at
  0.61 M env steps on the wipe, 0.56 of episodes fall against 0.75, and the command's gap is 0.21
  against 0.04). Studies made before it record ``init_std=1.0`` in their runs.
"""

from __future__ import annotations

from contactmimic.rl.configs import TrainCfg


def hand_recipe() -> TrainCfg:
    """The DragMesh-2 reference's PPO (the hand task, and the built-in press task): one full-batch
    minibatch x 5 epochs (the learning rate then stays off rsl_rl's floor: docs/learning.md), the
    critic sharing the actor's history trunk, the mean action starting near 0, PICA's weight the
    reference's 0.01 (0.25 was tried and lost by the stated rule: docs/learning.md)."""
    return TrainCfg(num_mini_batches=1, critic_encoder="shared", output_init_scale=0.01)


def tracking_recipe() -> TrainCfg:
    """mjlab's G1 tracking PPO (state-only MLP policy), with the two deviations above."""
    return TrainCfg(
        method="state_only",
        iterations=2000,
        num_steps_per_env=24,
        learning_rate=3e-4,
        fixed_std=None,
        init_std=0.3,
        entropy_coef=0.005,
        state_dims=(512,),
        state_feature_dim=256,
        hidden_dims=(128,),
        num_learning_epochs=5,
        num_mini_batches=4,
        schedule="fixed",
        desired_kl=0.01,
        save_interval=50,
    )
