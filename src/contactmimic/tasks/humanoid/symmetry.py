"""The G1 tracking task's left-right mirror (``envs.symmetry``): the reflection y -> -y of the robot's
sagittal plane, applied to every observation term and to the actions.

Under that reflection M = diag(1, -1, 1):
- a joint's angle goes to its mirror joint's (left <-> right), negated for roll and yaw joints (their
  axes lie in the plane's normal direction or in it, so a rotation about them reverses; pitch and knee
  axes are the plane's normal and keep their sign); ``tests/test_symmetry.py`` checks this table against
  MuJoCo's forward kinematics of the G1;
- a vector in a body frame (a position, a linear velocity, gravity) is M v = (x, -y, z); an angular
  velocity (a pseudovector) is -M w = (-x, y, -z);
- a rotation R expressed in a body frame is M R M; its first two columns, the observations' 6-D form
  ``[c0, c1]``, go to ``[M c0, -M c1]``;
- logical contact bodies, tracked bodies and prop parts named ``left_*`` and ``right_*`` swap.
The default pose (``KNEES_BENT``) and the action scales are their own mirrors, so joint positions
relative to the default and offset actions mirror by the joint table alone (also tested).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

from contactmimic.envs.symmetry import MirrorCfg, SignedPermutation
from contactmimic.errors import check

VECTOR = SignedPermutation.signs((1, -1, 1))
PSEUDOVECTOR = SignedPermutation.signs((-1, 1, -1))
ROTATION_6D = SignedPermutation.signs((1, -1, 1, -1, 1, -1))
POSE_9D = SignedPermutation.concat([VECTOR, ROTATION_6D])
"""A position and a rotation's first two columns, as ``body_pose`` and ``free_prop_pose`` lay them out."""


def mirror_name(name: str) -> str:
    """``left_x`` <-> ``right_x``; other names are their own mirrors."""
    for a, b in (("left", "right"), ("right", "left")):
        if name.startswith(a + "_"):
            return b + name[len(a) :]
    return name


def name_permutation(names: Sequence[str]) -> list[int]:
    """Entry i: the index of the mirror of ``names[i]`` (every mirror must be in ``names``)."""
    names = list(names)
    missing = [n for n in names if mirror_name(n) not in names]
    check(not missing, f"symmetry: no mirror for {missing} among {names}.")
    return [names.index(mirror_name(n)) for n in names]


def joint_sign(joint: str) -> float:
    """-1 for roll and yaw joints (the reflection reverses them), +1 for pitch joints and knees."""
    return -1.0 if ("_roll" in joint or "_yaw" in joint) else 1.0


def joint_mirror(joints: Sequence[str]) -> SignedPermutation:
    """The mirror of a per-joint value (angles, velocities, actions) in ``joints`` order."""
    perm = name_permutation(joints)
    return SignedPermutation(tuple(perm), tuple(joint_sign(joints[i]) for i in perm))


def _repeated(part: SignedPermutation, env: Any, width: int) -> SignedPermutation:
    """``part`` over each of the term's consecutive blocks of its width, none swapped."""
    check(width % part.width == 0, f"symmetry: a term of width {width} is not blocks of {part.width}.")
    return part.blocks(list(range(width // part.width)))


def _fixed(part: SignedPermutation, env: Any, width: int) -> SignedPermutation:
    return part


def _bodies(bodies: Sequence[str], env: Any, width: int) -> SignedPermutation:
    """A 9-D pose per tracked body, the bodies swapped left <-> right."""
    return POSE_9D.blocks(name_permutation(bodies))


def _contact_pairs(env: Any, width: int) -> SignedPermutation:
    """The (body, part) grid, row-major as ``flatten(1)`` of (N, B, P) lays it: both axes swapped by name."""
    spec = env.scene.contact
    bodies, parts = name_permutation(spec.body_names), name_permutation(spec.part_names)
    check(width == len(bodies) * len(parts), f"symmetry: a contact term of width {width} is not B x P.")
    index = [bodies[b] * len(parts) + parts[p] for b in range(len(bodies)) for p in range(len(parts))]
    return SignedPermutation(tuple(index), (1.0,) * width)


def tracking_mirror(joints: Sequence[str], bodies: Sequence[str]) -> MirrorCfg:
    """The tracking task's mirror, for its joint order and its tracked bodies (``body_pose``'s order)."""
    joint = joint_mirror(joints)
    return MirrorCfg(
        actions=joint,
        terms={
            "reference": functools.partial(_fixed, SignedPermutation.concat([joint, joint])),
            "anchor_pos_error": functools.partial(_fixed, VECTOR),
            "anchor_ori_error": functools.partial(_fixed, ROTATION_6D),
            "base_lin_vel": functools.partial(_fixed, VECTOR),
            "base_ang_vel": functools.partial(_fixed, PSEUDOVECTOR),
            "projected_gravity": functools.partial(_fixed, VECTOR),
            "joint_pos": functools.partial(_fixed, joint),
            "joint_vel": functools.partial(_fixed, joint),
            "last_action": functools.partial(_fixed, joint),
            "contact_command": _contact_pairs,
            "contact_labels": _contact_pairs,
            "body_pose": functools.partial(_bodies, tuple(bodies)),
            "free_prop_pose": functools.partial(_repeated, POSE_9D),
        },
    )
