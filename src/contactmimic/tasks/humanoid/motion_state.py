"""A clip as per-world tracking state: the reference as tensors, each world's frame index, and each
world's augmentation (``motion.augment``). Owned by the motion command (``commands.MotionCommand``)."""

from __future__ import annotations

from typing import Any

import mujoco
import torch

from contactmimic import quat
from contactmimic.errors import ConfigError
from contactmimic.motion.augment import NO_AUGMENTATION, AugmentCfg, AugmentStats
from contactmimic.motion.clip import MotionClip
from contactmimic.tasks.humanoid.tracking import END_EFFECTORS, TRACKED_BODIES

ANCHOR = "torso_link"


class MotionState:
    """The clip (and its paired clip, if any) as tensors, each world's frame index, and each world's
    augmentation (``motion.augment``).

    With a paired clip (the motion's inflated-geometry variant, same length), both clips' frames are
    stacked along time, the original's first: ``time`` indexes the stack, so every term reading
    ``body_pos[time]`` follows whichever clip its world tracks; ``offset`` is the first frame of the
    world's clip, ``label_offset`` that of the clip whose labels it is commanded."""

    def __init__(
        self, env: Any, clip: MotionClip, paired: MotionClip | None = None, augment: AugmentCfg = NO_AUGMENTATION
    ) -> None:
        if env.contact_sensor is not None and clip.contact_body_names:  # labels by name, in the scene's order
            names = (tuple(env.contact_sensor.spec.bodies), tuple(env.contact_sensor.spec.parts))
            clip = clip.contacts_as(*names)
            paired = None if paired is None else paired.contacts_as(*names)
        if paired is not None:
            _check_pair(clip, paired)
            clip = _stacked(clip, paired)
        self.num_segments = 1 if paired is None else 2
        robot_joints = [
            mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_JOINT, int(env.model.actuator_trnid[i, 0]))
            for i in env.actuator_ids.tolist()
        ]
        cols = clip.joint_index(robot_joints)
        missing = [b for b in TRACKED_BODIES if b not in clip.body_names]
        if missing:
            raise ConfigError(f"the clip lacks tracked bodies {missing}.")
        rows = [clip.body_names.index(b) for b in TRACKED_BODIES]
        dev = env.device
        f = lambda x: torch.as_tensor(x, dtype=torch.float32, device=dev)  # noqa: E731
        self.num_frames, self.fps = clip.num_frames // self.num_segments, clip.fps
        """Frames of one clip (the stack holds ``num_segments`` clips of this length)."""
        self.root_pos, self.root_quat = f(clip.root_pos), f(clip.root_quat)
        self.joint_pos, self.joint_vel = f(clip.joint_pos[:, cols]), f(clip.joint_vel[:, cols])
        self.body_pos, self.body_quat = f(clip.body_pos_w[:, rows]), f(clip.body_quat_w[:, rows])
        self.body_lin_vel, self.body_ang_vel = f(clip.body_lin_vel_w[:, rows]), f(clip.body_ang_vel_w[:, rows])
        self.root_lin_vel, self.root_ang_vel = f(clip.body_lin_vel_w[:, 0]), f(clip.body_ang_vel_w[:, 0])
        self.anchor = TRACKED_BODIES.index(ANCHOR)
        self.anchor_rot = quat.to_matrix(self.body_quat[:, self.anchor])  # (F, 3, 3)
        self.end_effectors = torch.tensor([TRACKED_BODIES.index(b) for b in END_EFFECTORS], device=dev)
        self.labels = torch.as_tensor(clip.contact_labels, dtype=torch.bool, device=dev)
        self.object_names = clip.object_names
        self.part_names = tuple(clip.part_names)
        self.object_pos, self.object_quat = f(clip.object_pos_w), f(clip.object_quat_w)
        c, p = len(clip.contact_body_names), len(clip.part_names)
        if clip.contact_points_w.size:
            missing = [link for link in clip.contact_frame_links if link not in TRACKED_BODIES]
            if missing:
                raise ConfigError(f"the clip's contact frame links {missing} are not tracked bodies {TRACKED_BODIES}.")
            self.contact_links = torch.tensor(
                [TRACKED_BODIES.index(link) for link in clip.contact_frame_links], device=dev
            )
            self.contact_points_w, self.contact_points_b = f(clip.contact_points_w), f(clip.contact_points_b)
        else:  # no contact points: the contact-distance reward is unavailable (``contact_distance_reward`` says so)
            self.contact_links = torch.zeros(0, dtype=torch.long, device=dev)
            self.contact_points_w = self.contact_points_b = torch.zeros(self.num_frames, 0, p, 3, device=dev)
        self.has_contact_points = bool(clip.contact_points_w.size) and c > 0
        self.free_parts, self.free_part_qpos, self.contact_points_o = _free_part_points(
            env, clip, self.contact_points_w
        )
        self.time = torch.zeros(env.num_envs, dtype=torch.long, device=dev)
        """(N,) each world's current frame in the stack."""
        n, shape = env.num_envs, tuple(self.labels.shape[1:])
        self.offset = torch.zeros(n, dtype=torch.long, device=dev)
        self.label_offset = torch.zeros(n, dtype=torch.long, device=dev)
        self.flip = torch.zeros((n, *shape), dtype=torch.bool, device=dev)
        self.off = torch.zeros((n, *shape), dtype=torch.bool, device=dev)
        self.stand_still = torch.zeros(n, dtype=torch.bool, device=dev)
        self.removed = torch.zeros(n, dtype=torch.bool, device=dev)
        self.augment = augment
        self.augment_stats = AugmentStats()
        self.active_pairs = self.labels[: self.num_frames].any(dim=0)
        """(B, P) pairs the original clip ever puts in contact (flips choose among them)."""

    @property
    def local_time(self) -> torch.Tensor:
        """(N,) each world's frame within its own clip."""
        return self.time - self.offset


def _free_part_points(
    env: Any, clip: MotionClip, points_w: torch.Tensor
) -> tuple[tuple[int, ...], tuple[int, ...], torch.Tensor]:
    """The parts that belong to a free prop (a box, a kicked chair): their indices, the qpos address
    of their prop's free joint, and (F, C, P, 3) the clip's contact points on every part in its
    prop's frame at that frame (the reference's prop pose), zero for parts of fixed props. The
    contact-distance reward carries these with the prop's simulated pose (``tracking.contact_targets``),
    so the target on a moved box moves with it; a fixed prop's points stay in the world frame."""
    empty = ((), (), torch.zeros(0, device=points_w.device))
    if env.contact_sensor is None or not clip.object_names or points_w.shape[1] == 0:
        return empty
    model = env.model
    parts, qadr, objects = [], [], []
    for p, geoms in enumerate(env.contact_sensor.spec.parts.values()):
        root = int(model.body_rootid[model.geom_bodyid[model.geom(geoms[0]).id]])
        name = model.body(root).name
        if (
            model.body_jntnum[root]
            and model.jnt_type[model.body_jntadr[root]] == mujoco.mjtJoint.mjJNT_FREE
            and name in clip.object_names
        ):
            parts.append(p), qadr.append(int(model.jnt_qposadr[model.body_jntadr[root]]))
            objects.append(clip.object_names.index(name))
    if not parts:
        return empty
    dev = points_w.device
    obj_pos = torch.as_tensor(clip.object_pos_w, dtype=torch.float32, device=dev)  # (F, O, 3)
    obj_quat = torch.as_tensor(clip.object_quat_w, dtype=torch.float32, device=dev)
    points_o = torch.zeros_like(points_w)
    for p, o in zip(parts, objects, strict=True):
        local = points_w[:, :, p] - obj_pos[:, None, o]  # (F, C, 3)
        points_o[:, :, p] = quat.rotate_inverse(obj_quat[:, None, o].expand(*local.shape[:2], 4), local)
    return tuple(parts), tuple(qadr), points_o


def _check_pair(clip: MotionClip, paired: MotionClip) -> None:
    for name in ("num_frames", "fps", "joint_names", "body_names", "contact_body_names", "part_names", "object_names"):
        if getattr(clip, name) != getattr(paired, name):
            raise ConfigError(
                f"the paired clip must match the clip in {name}: {getattr(paired, name)!r} vs {getattr(clip, name)!r}."
            )


def _stacked(clip: MotionClip, paired: MotionClip) -> MotionClip:
    """One clip holding both clips' frames, the original's first (velocities stay per clip)."""
    import numpy as np

    arrays = {}
    for name in (
        "root_pos",
        "root_quat",
        "joint_pos",
        "joint_vel",
        "body_pos_w",
        "body_quat_w",
        "body_lin_vel_w",
        "body_ang_vel_w",
        "object_pos_w",
        "object_quat_w",
        "contact_labels",
        "contact_points_w",
        "contact_points_b",
    ):
        a, b = getattr(clip, name), getattr(paired, name)
        if a.size == 0 and b.size == 0:
            continue
        if (a.size == 0) != (b.size == 0):
            raise ConfigError(f"the paired clip must have {name} exactly when the clip has.")
        arrays[name] = np.concatenate([a, b], axis=0)
    return clip.with_(**arrays)
