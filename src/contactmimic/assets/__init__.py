"""The models: the G1 (robot, logical contact bodies, IK sites, its facts table), parametric props,
the procedural SMPL-X hand, and articulated objects with their importers.

This layer knows no task, clip or env: it builds ``mujoco.MjSpec`` pieces that ``motion/`` and
``tasks/`` assemble into scenes (as mjlab's ``asset_zoo``).
"""
