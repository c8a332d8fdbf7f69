"""Terms of the CONTACTMimic tracking task: BeyondMimic-style tracking rewards and terminations, the
contact terms and the reference observations.

The reference comes from the motion command (``commands.MotionCommand``, reached with
``motion_command(env)``), which also publishes the contact command as ``env.commands["contact"]``.
Robot quantities come from sensors: frame position, orientation and velocities of the anchor and
tracked bodies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from contactmimic.contact import kernels
from contactmimic.contact.rewards import contact_distance, label_matching
from contactmimic.contact.spec import link_contact_sensor_name
from contactmimic.errors import ConfigError, check
from contactmimic.tasks.humanoid.commands import motion_command
from contactmimic.tasks.humanoid.robot_frames import robot_frames
from contactmimic.tasks.humanoid.tracking import ERROR_KINDS, tracking_state


class TrackingReward:
    """exp(-err^2 / std^2) of one tracking error: ``kind`` in anchor_pos, anchor_ori, body_pos,
    body_ori, body_lin_vel, body_ang_vel (body terms relative to the anchor, averaged over bodies).
    The six terms share one ``tracking_state`` per step."""

    KINDS = ERROR_KINDS

    def __init__(self, env: Any, kind: str, std: float) -> None:
        if kind not in self.KINDS:
            raise ConfigError(f"TrackingReward kind must be one of {self.KINDS}, got {kind!r}.")
        self.kind, self.std = kind, std

    def error(self, env: Any) -> torch.Tensor:
        """(N,) the squared error."""
        return tracking_state(env).errors[self.kind]

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.exp(-self.error(env) / self.std**2)


class WorldPositionReward:
    """exp(-mean_b |p_b - p_ref,b|^2 / std^2) over ``bodies`` (tracked bodies; default the two feet,
    the ankle roll links), positions in the world frame: those bodies where the reference puts them.
    mjlab's terms see a body only as one of 14 relative to the torso (std 0.3 m), so a policy that
    braces in a staggered stance (one foot 0.25 m forward, the other 0.19 m back, on the wipe) or
    leans its chest on the board 0.29 m ahead of the reference pays almost nothing for it."""

    def __init__(
        self, env: Any, std: float = 0.1, bodies: tuple[str, ...] = ("left_ankle_roll_link", "right_ankle_roll_link")
    ) -> None:
        from contactmimic.tasks.humanoid.tracking import TRACKED_BODIES

        bad = [b for b in bodies if b not in TRACKED_BODIES]
        check(
            bool(bodies) and not bad,
            f"WorldPositionReward: {bad or 'no bodies'} not tracked; valid: {list(TRACKED_BODIES)}.",
        )
        self.std = std
        self.bodies = [TRACKED_BODIES.index(b) for b in bodies]

    def error(self, env: Any) -> torch.Tensor:
        """(N,) the bodies' mean squared position error (m^2)."""
        command = motion_command(env)
        pos = command.frames.get(env)[0][:, self.bodies]
        reference = command.state.body_pos.index_select(0, command.state.time)[:, self.bodies]
        return (pos - reference).square().sum(-1).mean(-1)

    def __call__(self, env: Any) -> torch.Tensor:
        return torch.exp(-self.error(env) / self.std**2)


FeetPositionReward = WorldPositionReward
"""The feet's term (``feet_std``), the default bodies; the name the feet lever was recorded with."""


class FreePropPositionReward:
    """exp(-|p - p_ref|^2 / std^2) of each free prop (a box) against the clip's pose of it at the
    clock, world frame, averaged over the props; counted only in a world whose command asks for
    contact with that prop at this step, so "off" (or a flipped pair) leaves nothing to gain from
    moving it. Without it, nothing in the reward asks for the box to go anywhere: the contact
    targets ride on the box (``tracking.contact_targets``), so touching it where it lies is worth as
    much as lifting it, and the pick-up policy pushed the box 15 cm and lifted it 0.7 (the clip: 18)."""

    def __init__(self, env: Any, std: float = 0.1) -> None:
        state = motion_command(env).state
        check(
            bool(state.free_parts),
            "FreePropPositionReward needs a free prop whose parts the clip's contacts use; this scene has none.",
        )
        model = env.model
        self.std = std
        self.addresses, self.objects, self.parts = [], [], []
        for adr in sorted(set(state.free_part_qpos)):
            joint = next(j for j in range(model.njnt) if int(model.jnt_qposadr[j]) == adr)
            self.addresses.append(adr)
            self.objects.append(state.object_names.index(model.body(int(model.jnt_bodyid[joint])).name))
            self.parts.append([p for p, a in zip(state.free_parts, state.free_part_qpos, strict=True) if a == adr])

    def __call__(self, env: Any) -> torch.Tensor:
        command = motion_command(env)
        state, qpos, contact = command.state, env.sim.qpos, env.commands["contact"]
        total = torch.zeros(env.num_envs, device=contact.device)
        for adr, obj, parts in zip(self.addresses, self.objects, self.parts, strict=True):
            reference = state.object_pos.index_select(0, state.time)[:, obj]  # (N, 3)
            error = (qpos[:, adr : adr + 3].to(reference.dtype) - reference).square().sum(-1)
            asked = contact[:, :, parts].flatten(1).any(dim=1)
            total += torch.exp(-error / self.std**2) * asked
        return total / len(self.addresses)


class AnchorTermination:
    """The anchor's height error above ``height`` m, or its tilt error (the z component of gravity in
    the anchor frame, robot vs reference, as mjlab's) above ``gravity``."""

    def __init__(self, env: Any, height: float = 0.25, gravity: float = 0.8) -> None:
        self.height, self.gravity = height, gravity

    def __call__(self, env: Any) -> torch.Tensor:
        state = tracking_state(env)
        return (state.anchor_height_error > self.height) | (state.gravity_error > self.gravity)


class EndEffectorTermination:
    """Any end effector's height error above ``height`` m."""

    def __init__(self, env: Any, height: float = 0.25) -> None:
        self.height = height

    def __call__(self, env: Any) -> torch.Tensor:
        return (tracking_state(env).end_effector_height_error > self.height).any(dim=1)


def motion_ended(env: Any) -> torch.Tensor:
    """The world has reached the clip's last frame (a time-out)."""
    m = motion_command(env).state
    return m.local_time >= m.num_frames - 1


def contact_label_matching(env: Any, sparse_lambda: float | None = None, pairs: str = "motion") -> torch.Tensor:
    """r_lm = (TPR + TNR) / 2 of the measured labels against the command, or TPR - lambda FPR, over
    the (body, part) pairs the clip ever puts in contact (``pairs="motion"``, the default: then a
    false contact costs what a missed one does) or over every pair (``"all"``)."""
    if pairs not in ("motion", "all"):
        raise ConfigError(f"contact_label_matching: pairs must be 'motion' or 'all', got {pairs!r}.")
    scored = motion_command(env).state.active_pairs if pairs == "motion" else None
    return label_matching(env.contact.labels, env.commands["contact"], sparse_lambda=sparse_lambda, pairs=scored)


def root_lin_vel_b(env: Any) -> torch.Tensor:
    """(N, 3) the pelvis's linear velocity in its own frame (privileged: a real robot estimates it)."""
    return robot_frames(env).lin_vel_b


class ContactDistanceReward:
    """r_cd: each commanded body's reference contact point (carried by its frame link) pulled toward
    the reference contact point on the commanded part (Gaussian, ``sigma``), minus a linear penalty
    for each non-commanded body within ``margin`` of a part (distances from the scene's distance
    sensors; parts without them count as far)."""

    def __init__(self, env: Any, sigma: float = 0.2, margin: float = 0.05) -> None:
        if not motion_command(env).state.has_contact_points:
            raise ConfigError(
                "the contact-distance reward needs a clip with contact points (contact_points_w/_b, "
                "derived at import when the clip has objects); this clip has none."
            )
        self.sigma, self.margin = sigma, margin

    def __call__(self, env: Any) -> torch.Tensor:
        to_reference = tracking_state(env).contact_point_distance
        to_part = torch.nan_to_num(env.contact.distances, nan=1.0).clamp(min=0.0)
        return contact_distance(to_reference, to_part, env.commands["contact"], sigma=self.sigma, margin=self.margin)


ALLOWED_CONTACT_LINKS = ("left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link")
"""Links whose contacts are never undesired (feet and hands), as in BeyondMimic."""


class UndesiredContacts:
    """The number of robot links (other than ``ALLOWED_CONTACT_LINKS``) touching anything with more
    than ``threshold`` N, not counting a link whose logical contact body is commanded to touch some
    part now (sitting on the seat is wanted, not undesired). Reads the ``linkcontact:<link>``
    sensors of ``contact.spec.add_link_contact_sensors``; ``links`` defaults to all of them."""

    def __init__(self, env: Any, threshold: float = 1.0, links: Sequence[str] | None = None) -> None:
        prefix = "linkcontact:"
        available = [n[len(prefix) :] for n in env.sensors.names if n.startswith(prefix)]
        links = list(available if links is None else links)
        missing = [link for link in links if link not in available]
        if missing or not links:
            raise ConfigError(
                f"UndesiredContacts needs link contact sensors for {missing or 'some links'}; the scene "
                f"has them for {available} (add them with add_link_contact_sensors)."
            )
        cols = env.sensors.columns([link_contact_sensor_name(link) for link in links]).view(len(links), -1)
        self._force_cols = cols[:, 1:4].flatten()
        self.threshold, self._count = threshold, len(links)
        # each link's logical contact body (its column of the command), or the extra always-False column
        bodies = list(env.contact_sensor.spec.bodies.items()) if env.contact_sensor is not None else []
        owner = {link: i for i, (_, members) in enumerate(bodies) for link in members}
        self._body_of_link = torch.tensor([owner.get(link, len(bodies)) for link in links])
        self._force_cols_np = self._force_cols.view(len(links), 3).numpy().astype(np.int64)
        self._body_of_link_np = self._body_of_link.numpy().astype(np.int64)

    def __call__(self, env: Any) -> torch.Tensor:
        command = env.commands.get("contact")
        if kernels.usable(env.sensordata):  # one compiled pass on CPU, tested equal to the torch formulas
            return kernels.undesired_link_contacts(
                env.sensordata, self._force_cols_np, self._body_of_link_np, command, self.threshold
            )
        return self.torch_count(env)

    def torch_count(self, env: Any) -> torch.Tensor:
        """The count in torch operations: the compiled pass's reference, and the path off the CPU."""
        force = env.sensordata.index_select(1, self._force_cols).view(env.num_envs, self._count, 3).norm(dim=-1)
        touching = force > self.threshold  # (N, L)
        command = env.commands.get("contact")
        if command is not None:
            wanted = torch.cat(
                [command.any(dim=-1), torch.zeros(env.num_envs, 1, dtype=torch.bool, device=env.device)], dim=1
            )
            touching &= ~wanted[:, self._body_of_link]
        return touching.sum(dim=1).float()


class UndesiredContactTermination:
    """Ends a world's episode when any of ``links`` touches anything with more than ``threshold`` N
    while its logical contact body is not commanded to touch (``UndesiredContacts``' count above 0): a
    support the motion does not have, such as the torso on the whiteboard, priced as a fall instead of
    -0.1 per step (what a policy that leans gives up is every later step's reward)."""

    def __init__(self, env: Any, links: Sequence[str] = ("torso_link",), threshold: float = 1.0) -> None:
        self._count = UndesiredContacts(env, threshold=threshold, links=links)

    def __call__(self, env: Any) -> torch.Tensor:
        return self._count(env) > 0


def reference_joints(env: Any) -> torch.Tensor:
    """(N, 2J) the reference joint positions and velocities at each world's frame."""
    m = motion_command(env).state
    return torch.cat([m.joint_pos[m.time], m.joint_vel[m.time] * 0.1], dim=1)


def anchor_position_error(env: Any) -> torch.Tensor:
    """(N, 3) the reference anchor's position in the robot anchor's frame (needs a state estimator)."""
    return tracking_state(env).anchor_observation[:, :3]


def base_ang_vel_b(env: Any) -> torch.Tensor:
    """(N, 3) the pelvis's angular velocity in its own frame (what the pelvis IMU's gyro reads)."""
    return robot_frames(env).ang_vel_b


def projected_gravity_b(env: Any) -> torch.Tensor:
    """(N, 3) the gravity direction in the pelvis frame (what the IMU's orientation estimate gives)."""
    return robot_frames(env).gravity_b


def body_pose_b(env: Any) -> torch.Tensor:
    """(N, B * 9) privileged: every tracked body's position (3) and orientation (first two rotation
    columns, 6) in the robot anchor's frame (mjlab's critic ``body_pos`` and ``body_ori``)."""
    return robot_frames(env).body_pose_b


class FreePropPose:
    """(N, K * 9) privileged: each free prop's position (3) and orientation (first two rotation
    columns, 6) in the robot anchor's frame, read from the simulated state (a real robot would need a
    tracker; the critic only). K = the clip's free props, in qpos order."""

    def __init__(self, env: Any) -> None:
        self.addresses = sorted(set(motion_command(env).state.free_part_qpos))
        if not self.addresses:
            raise ConfigError(
                "FreePropPose needs a free prop whose parts the clip's contacts use; this scene has none."
            )
        self.frames = motion_command(env).frames

    def __call__(self, env: Any) -> torch.Tensor:
        from contactmimic import quat
        from contactmimic.tasks.humanoid.robot_frames import TORSO

        pos, q, _, _ = self.frames.get(env)
        anchor_pos, anchor_q = pos[:, TORSO], q[:, TORSO]
        qpos = env.sim.qpos
        out = []
        for adr in self.addresses:
            p, o = qpos[:, adr : adr + 3].to(pos.dtype), qpos[:, adr + 3 : adr + 7].to(q.dtype)
            rel = quat.rotate_inverse(anchor_q, p - anchor_pos)
            rot = quat.to_matrix(quat.mul(quat.conj(anchor_q), o))
            out.append(torch.cat([rel, rot[..., :2].transpose(-1, -2).flatten(-2)], dim=-1))
        return torch.cat(out, dim=-1)


def anchor_orientation_error(env: Any) -> torch.Tensor:
    """(N, 6) the reference anchor's orientation (first two rotation columns) in the robot anchor's
    frame: what an IMU and the reference give without a state estimator."""
    return tracking_state(env).anchor_observation[:, 3:]


class NoisyContactCommand:
    """(N, B * P) the contact command as 0/1 plus uniform noise in [-noise, noise]."""

    def __init__(self, env: Any, noise: float = 0.1) -> None:
        self.noise = noise

    def __call__(self, env: Any) -> torch.Tensor:
        c = env.commands["contact"].flatten(1).float()
        return c + (torch.rand(c.shape, generator=env.generator, device=env.device) * 2 - 1) * self.noise
