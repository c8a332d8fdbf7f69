"""The contact-patch taxel model: each taxel reads the normal pressure under it.

Why not MuJoCo touch sensors: a touch sensor sums the normal force of the contacts *inside* its
site's box. A flex object (the towel, the sponge) meets the hand at a few vertices, so only the
handful of taxels whose boxes hold a vertex ever read anything (1-3 % active per frame, issue 23),
while a real elastomer skin spreads a point load over a patch of neighbouring taxels. Here every
active contact between a hand segment and anything else is spread over that segment's taxels by a
Gaussian kernel in the pad's surface:

    P_i = sum_c F_c exp(-|r_ic|^2 / (2 sigma^2)) / (2 pi sigma^2)        (Pa)

with F_c the contact's normal force (``mj_contactForce``), r_ic the offset from taxel i to the
contact point projected into the pad's plane (the taxel site's xy plane), sigma the skin's spread
(``sigma`` m). The kernel integrates to 1 over the plane, so a segment's taxels sum to its total
normal force times the taxel density: pressure, not force, as the sensor measures. Readings
saturate like a piezo-resistive taxel, raw = 4095 (1 - exp(-P / P0)), plus Gaussian read noise of
``noise`` counts, rounded and clipped to 0..4095.

Only contacts with an active constraint count (``efc_address >= 0``); a contact between two
segments of the same hand (a curled finger touching the palm) presses both.
"""

from __future__ import annotations

import mujoco
import numpy as np

from contactmimic.errors import check
from contactmimic.tactile.layout import RAW_MAX


class ContactPatchModel:
    """Raw taxel readings of one or more hands from the contacts of a MuJoCo state."""

    def __init__(
        self,
        model: mujoco.MjModel,
        taxel_sites: dict[str, list[int]],
        *,
        sigma: float = 0.003,
        pressure_scale: float = 5e4,
        noise: float = 6.0,
    ) -> None:
        check(
            sigma > 0 and pressure_scale > 0 and noise >= 0,
            f"contact patch: need sigma > 0, pressure_scale > 0, noise >= 0; got {sigma}, {pressure_scale}, {noise}.",
        )
        self.model = model
        self.sigma, self.pressure_scale, self.noise = sigma, pressure_scale, noise
        self.hands = tuple(taxel_sites)
        self._sites = {h: np.asarray(s, dtype=int) for h, s in taxel_sites.items()}
        # per body carrying taxels: (hand, indices into that hand's taxels, their site ids)
        self._by_body: dict[int, list[tuple[str, np.ndarray, np.ndarray]]] = {}
        for hand, sites in self._sites.items():
            bodies = model.site_bodyid[sites]
            for body in np.unique(bodies):
                idx = np.flatnonzero(bodies == body)
                self._by_body.setdefault(int(body), []).append((hand, idx, sites[idx]))
        self._force = np.zeros(6)

    def pressure(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """(T,) float64 pressure (Pa) under every taxel of each hand, noise-free."""
        out = {h: np.zeros(len(s)) for h, s in self._sites.items()}
        m = self.model
        norm = 1.0 / (2 * np.pi * self.sigma**2)
        for i in range(data.ncon):
            contact = data.contact[i]
            if contact.efc_address < 0:
                continue
            bodies = {int(m.geom_bodyid[g]) for g in contact.geom if g >= 0}
            bodies &= self._by_body.keys()
            if not bodies:
                continue
            mujoco.mj_contactForce(m, data, i, self._force)
            fn = self._force[0]
            if fn <= 0:
                continue
            point = contact.pos
            for body in bodies:
                for hand, idx, sites in self._by_body[body]:
                    offset = point - data.site_xpos[sites]  # (n, 3) world
                    normal = data.site_xmat[sites].reshape(-1, 3, 3)[:, :, 2]  # the pads' z axes
                    in_plane = offset - np.sum(offset * normal, axis=1, keepdims=True) * normal
                    r2 = np.sum(in_plane * in_plane, axis=1)
                    out[hand][idx] += fn * norm * np.exp(-r2 / (2 * self.sigma**2))
        return out

    def raw(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
        """(T,) uint16 readings of each hand: saturated pressure plus read noise (none without ``rng``)."""
        out = {}
        for hand, p in self.pressure(data).items():
            value = RAW_MAX * (1.0 - np.exp(-p / self.pressure_scale))
            if rng is not None and self.noise > 0:
                value = value + rng.normal(0.0, self.noise, value.shape)
            out[hand] = np.clip(np.round(value), 0, RAW_MAX).astype(np.uint16)
        return out
