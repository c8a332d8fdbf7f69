"""Decode the bulk ``sensordata`` into contact label maps, forces and distances ``(N, B, P)``.

All work is a few gathers and one matrix product per step, with no per-world Python loop. A pair
touches when the norm of its net contact force exceeds ``ContactSpec.force_threshold``; a logical
(body, part) touches when any of its (link, part geom) pairs does (OR), its force is the sum over
pairs and its distance the minimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numba
import numpy as np
import torch

from contactmimic.contact.spec import CONTACT_WIDTH, ContactSpec, contact_sensor_name, distance_sensor_name
from contactmimic.sim.spec import SensorIndex


@dataclass(frozen=True)
class ContactState:
    """Contact of every world at one instant."""

    labels: torch.Tensor
    """(N, B, P) bool: body b touches part p with force above the threshold."""
    forces: torch.Tensor
    """(N, B, P) float: summed net contact force norm (N) between body b's links and part p."""
    distances: torch.Tensor
    """(N, B, P) float: smallest surface distance (m, negative when penetrating), clipped at the cutoff;
    NaN for parts outside ``ContactSpec.distance_parts``."""


class ContactSensor:
    """Reads the sensors that ``add_contact_sensors`` added, for a model compiled from that spec."""

    def __init__(self, model: mujoco.MjModel, spec: ContactSpec, *, device: torch.device | str = "cpu") -> None:
        self.spec = spec
        self.num_bodies = len(spec.bodies)
        self.num_parts = len(spec.parts)
        index = SensorIndex(model)
        pairs = spec.pairs()
        cols = index.columns([contact_sensor_name(link, g) for _, _, link, g in pairs])
        cols = cols.reshape(len(pairs), CONTACT_WIDTH)
        self._found_cols = cols[:, 0].to(device)  # (K,): how many contacts MuJoCo found for the pair
        self._force_cols = cols[:, 1:].to(device)  # (K, 3)
        measured = [i for i, (_, p, _, _) in enumerate(pairs) if spec.measures_distance(p)]
        self._dist_cols = index.columns([distance_sensor_name(pairs[i][2], pairs[i][3]) for i in measured]).to(device)
        flat = torch.tensor([b * self.num_parts + p for b, p, _, _ in pairs], dtype=torch.long, device=device)
        self._pair_to_cell = flat  # (K,) index into B * P
        self._dist_to_cell = flat[measured]  # (K_d,) cells of the pairs with distance sensors
        cells = self.num_bodies * self.num_parts
        unmeasured = torch.ones(cells, dtype=torch.bool, device=device)
        unmeasured[self._dist_to_cell] = False
        self._dist_fill = torch.where(unmeasured, float("nan"), float(spec.distance_cutoff))
        assign = torch.zeros(len(pairs), self.num_bodies * self.num_parts, dtype=torch.float64, device=device)
        assign[torch.arange(len(pairs)), flat] = 1.0
        self._assign = {torch.float64: assign, torch.float32: assign.float()}  # (K, B * P) 0/1, per dtype
        # one pair per cell, in cell order (one link, one geom each): the reductions are the identity
        self._one_to_one = flat.tolist() == list(range(cells)) and len(measured) == len(pairs)
        # index arrays for the compiled CPU path; distances reduce by a padded gather: cell c takes the
        # minimum over entries _dist_gather[c] of [pair distances..., cutoff, NaN] (cutoff pads, NaN = unmeasured)
        self._force_cols_np = self._force_cols.cpu().numpy()
        self._pair_to_cell_np = flat.cpu().numpy()
        self._dist_cols_np = self._dist_cols.cpu().numpy()
        cell_pairs = [[] for _ in range(cells)]
        for k, cell in enumerate(self._dist_to_cell.tolist()):
            cell_pairs[cell].append(k)
        width = 1 + max(len(c) for c in cell_pairs)  # every measured cell also takes the cutoff
        pad, nan = len(measured), len(measured) + 1
        self._dist_gather = np.array([c + [pad] * (width - len(c)) if c else [nan] * width for c in cell_pairs])

    def pair_forces(self, sensordata: torch.Tensor) -> torch.Tensor:
        """(N, K) net contact force norm of every (link, part geom) pair, in ``spec.pairs()`` order."""
        force_pairs = sensordata[:, self._force_cols]  # (N, K, 3)
        return torch.linalg.vector_norm(force_pairs, dim=-1)

    def found(self, sensordata: torch.Tensor) -> torch.Tensor:
        """(N, B, P) bool: MuJoCo has a contact between the body and the part (they touch or
        penetrate), whatever force the solver gave it. In a kinematic replay, where forces are not
        those of a physical motion, this is the simulator's view of contact to compare labels with."""
        n = sensordata.shape[0]
        found = (sensordata[:, self._found_cols] > 0).to(torch.float32) @ self._assign[torch.float32]
        return (found > 0).reshape(n, self.num_bodies, self.num_parts)

    def read(self, sensordata: torch.Tensor) -> ContactState:
        """Decode ``sensordata (N, nsensordata)``, float32 or float64, into a ``ContactState``.

        On CPU the decoding is one compiled pass (numba) over a view of the same memory: at these
        sizes torch's per-operation cost dominates (0.7 ms for 64 worlds x 180 pairs, against about
        0.03 ms); elsewhere it runs in torch. Both give the same values (tests/test_contact.py)."""
        if sensordata.device.type == "cpu" and not sensordata.requires_grad:
            return self._read_numpy(sensordata.numpy())
        return self._read_torch(sensordata)

    def _read_numpy(self, sensordata: np.ndarray) -> ContactState:
        n, cells = sensordata.shape[0], self.num_bodies * self.num_parts
        forces = np.empty((n, cells), sensordata.dtype)
        labels = np.empty((n, cells), np.bool_)
        distances = np.empty((n, cells), sensordata.dtype)
        _decode(
            sensordata,
            self._force_cols_np,
            self._pair_to_cell_np,
            self._dist_cols_np,
            self._dist_gather,
            float(self.spec.force_threshold),
            float(self.spec.distance_cutoff),
            forces,
            labels,
            distances,
        )
        shape = (n, self.num_bodies, self.num_parts)
        f = torch.from_numpy
        return ContactState(
            labels=f(labels).reshape(shape), forces=f(forces).reshape(shape), distances=f(distances).reshape(shape)
        )

    def _read_torch(self, sensordata: torch.Tensor) -> ContactState:
        n = sensordata.shape[0]
        shape = (n, self.num_bodies, self.num_parts)
        force_pairs = self.pair_forces(sensordata)  # (N, K)
        dist_pairs = sensordata[:, self._dist_cols]  # (N, K)
        if self._one_to_one:
            return ContactState(
                labels=(force_pairs > self.spec.force_threshold).reshape(shape),
                forces=force_pairs.reshape(shape),
                distances=dist_pairs.reshape(shape),
            )
        assign = self._assign[sensordata.dtype]
        touching_pairs = (force_pairs > self.spec.force_threshold).to(assign.dtype)
        forces = (force_pairs @ assign).reshape(shape)
        labels = (touching_pairs @ assign).reshape(shape) > 0
        distances = self._dist_fill.to(dist_pairs.dtype).expand(n, -1).clone()
        distances = distances.scatter_reduce(1, self._dist_to_cell.expand(n, -1), dist_pairs, reduce="amin")
        return ContactState(labels=labels, forces=forces, distances=distances.reshape(shape))


@numba.njit(cache=True)
def _decode(
    sensordata, force_cols, pair_to_cell, dist_cols, dist_gather, threshold, cutoff, forces, labels, distances
):  # pragma: no cover - compiled; tested against ContactSensor._read_torch
    """Per world: pair force norms summed into cells (OR of pairs above ``threshold`` for labels),
    and each cell's smallest pair distance (with the cutoff; NaN where the cell has none)."""
    n, k_pairs = sensordata.shape[0], force_cols.shape[0]
    pad, unmeasured = dist_cols.shape[0], dist_cols.shape[0] + 1
    for i in range(n):
        forces[i, :] = 0.0
        labels[i, :] = False
        for k in range(k_pairs):
            norm = 0.0
            for axis in range(3):
                value = sensordata[i, force_cols[k, axis]]
                norm += value * value
            norm = np.sqrt(norm)
            cell = pair_to_cell[k]
            forces[i, cell] += norm
            if norm > threshold:
                labels[i, cell] = True
        for c in range(dist_gather.shape[0]):
            if dist_gather[c, 0] == unmeasured:
                distances[i, c] = np.nan
                continue
            best = cutoff
            for m in range(dist_gather.shape[1]):
                j = dist_gather[c, m]
                if j != pad and sensordata[i, dist_cols[j]] < best:
                    best = sensordata[i, dist_cols[j]]
            distances[i, c] = best
