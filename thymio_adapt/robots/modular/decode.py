"""
CPPN -> body in the seed's four steps.

Paper Sec. III-A; AREFramework GenomeDecoder.cpp (GD) and Morphology_CPPNMatrix.cpp (MCM; MCS =
its branches with multi-segmented legs; see ``constants``):

1. skeleton: the CPPN's first output at every voxel of the matrix (one vectorised query), the
   inputs being the raw voxel indices -5..5 and their distance to the centre (GD:150-173);
2. repair: the base ring around the head slot is added, the head's column emptied, voxels not
   connected (26-neighbourhood) to the base removed, unsupported voxels (none of the 9 below
   filled) removed layer by layer from the bottom -- then connectivity is checked once more
   (our addition: overhang removal can cut a region off);
3. organs: skeleton faces pointing along +-x / +-y into free space are candidate sites, visited
   bottom-up; the CPPN queried at each site's voxel gives the organ type (highest of the four
   component outputs; raw indices as MCS:537-540) and its roll about the surface normal (last
   output x 30 deg, queried at the rounded raw indices, MCM:402-420);
4. manufacturability, in the original's order (ORG testOrgan:280-286, repressOrgan:288-299): an
   organ colliding with the skeleton, the head or an accepted organ is removed (box test), so is
   one the assembly gripper cannot reach (``gripper_access``, ORG:348-419) and one that makes
   the body larger than ``size_limit`` (MC dimension_limit 0.55 m; see ``constants``).
Limits: 8 organs on the head, at most 4 of them joints, one organ on each joint's end cuboid
(whose faces are queried again, so legs of several segments appear, depth <= 4), 16 in total.

CPPN outputs, in the paper's order: skeleton, wheel, sensor, joint, caster, orientation.
(The original code orders them orientation, skeleton, wheel, sensor, joint, caster.)
May import numpy and this package only.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from thymio_adapt.robots.modular.body import Body, Organ
from thymio_adapt.robots.modular.constants import JOINT, MorphologyParams
from thymio_adapt.robots.modular.geometry import (
    boxes_overlap,
    cuboid_faces,
    gripper_envelope,
    organ_parts,
    skeleton_head_bounds,
)

Cppn = Callable[[np.ndarray], np.ndarray]  # (N, 4) -> (N, 6)

_DIRS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def cppn_inputs(points_idx: np.ndarray, divisor: float = 1.0) -> np.ndarray:
    """
    Map (N, 3) voxel coordinates to (N, 4) CPPN inputs.

    (N, 3) voxel coordinates (index units, may be fractional) divided by ``divisor`` (1: the raw
    indices as GD:153-156 feeds them; 5: main MCM:437-443's organ query), and their distance to
    the matrix centre.
    """
    q = np.asarray(points_idx, float) / divisor
    return np.column_stack([q, np.linalg.norm(q, axis=1)])


def _organ_query(cppn: Cppn, pts_idx: np.ndarray, p: MorphologyParams):
    """(N, 4) component outputs and (N,) orientation outputs at (N, 3) voxel coordinates."""
    pts_idx = np.asarray(pts_idx, float)
    out = np.asarray(cppn(cppn_inputs(pts_idx, p.organ_input_divisor)))
    roll_pts = np.rint(pts_idx)  # MCM:407-411: rounded raw indices
    if p.organ_input_divisor == 1.0 and np.array_equal(roll_pts, pts_idx):
        roll_out = out
    else:
        roll_out = np.asarray(cppn(cppn_inputs(roll_pts, 1.0)))
    return out[:, 1:5], roll_out[:, 5]


def _shift(a: np.ndarray, d: tuple[int, int, int]) -> np.ndarray:
    """Return ``a`` shifted by ``d`` with zero fill (out[x] = a[x - d])."""
    out = np.zeros_like(a)
    src = tuple(slice(max(0, -k), a.shape[i] - max(0, k)) for i, k in enumerate(d))
    dst = tuple(slice(max(0, k), a.shape[i] - max(0, -k)) for i, k in enumerate(d))
    out[dst] = a[src]
    return out


_N26 = [
    (a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)
]


def connected_to(seed: np.ndarray, filled: np.ndarray) -> np.ndarray:
    """Voxels of ``filled`` 26-connected to ``seed`` (flood fill by repeated dilation)."""
    reach = seed & filled
    while True:
        grown = reach.copy()
        for d in _N26:
            grown |= _shift(reach, d)
        grown &= filled
        if np.array_equal(grown, reach):
            return reach
        reach = grown


def base_ring(p: MorphologyParams) -> np.ndarray:
    n, h = p.n, p.half_extent
    idx = np.arange(n) - h
    i, j = np.meshgrid(idx, idx, indexing="ij")
    outer = (np.abs(i) <= p.head_limit + p.base_thickness) & (
        np.abs(j) <= p.head_limit + p.base_thickness
    )
    inner = (np.abs(i) <= p.head_limit) & (np.abs(j) <= p.head_limit)
    ring = np.zeros((n, n, n), bool)
    ring[:, :, : p.base_height] = (outer & ~inner)[:, :, None]
    return ring


def head_column(p: MorphologyParams) -> np.ndarray:
    n, h = p.n, p.half_extent
    idx = np.arange(n) - h
    i, j = np.meshgrid(idx, idx, indexing="ij")
    col = (np.abs(i) <= p.head_limit) & (np.abs(j) <= p.head_limit)
    return np.broadcast_to(col[:, :, None], (n, n, n)).copy()


def repair_skeleton(raw: np.ndarray, p: MorphologyParams) -> tuple[np.ndarray, dict[str, int]]:
    """Step 2. Returns the repaired matrix and how many voxels each rule removed."""
    ring = base_ring(p)
    vox = (raw | ring) & ~head_column(p)
    kept = connected_to(ring, vox)
    repairs = {"voxels_disconnected": int((vox & ~kept).sum())}
    vox = kept
    removed = 0
    for z in range(p.base_height, p.n):
        below = vox[:, :, z - 1]
        support = np.zeros_like(below)
        for a in (-1, 0, 1):
            for b in (-1, 0, 1):
                support |= _shift(below, (a, b))
        keep = vox[:, :, z] & support
        removed += int((vox[:, :, z] & ~keep).sum())
        vox[:, :, z] = keep
    repairs["voxels_overhang"] = removed
    kept = connected_to(ring, vox)
    repairs["voxels_disconnected"] += int((vox & ~kept).sum())
    return kept, repairs


def surface_sites(vox: np.ndarray, p: MorphologyParams) -> list[tuple[int, int, int, int, int]]:
    """
    Step 3a: find the surface sites of the skeleton.

    Step 3a: (i, j, k, dx, dy) for faces of filled voxels whose +-x/+-y neighbour is inside the
    matrix, empty and not the head's slot; sorted bottom-up, then by position (GD
    findSkeletonSurface visits regions and sorts by z; within a layer our order is lexicographic).
    """
    h = p.half_extent
    head = head_column(p)
    sites = []
    for a, b, c in np.argwhere(vox):
        for dx, dy in _DIRS:
            na, nb = a + dx, b + dy
            if not (0 <= na < p.n and 0 <= nb < p.n):
                continue  # GD: neighbours outside -h..h are not surface
            if vox[na, nb, c] or head[na, nb, c]:
                continue
            sites.append((int(a - h), int(b - h), int(c - h), dx, dy))
    sites.sort(key=lambda s: (s[2], s[0], s[1], s[3], s[4]))
    return sites


class _Placer:
    """Step 4 bookkeeping: accepted organs' boxes, skeleton/head occupancy and the limits."""

    def __init__(self, vox: np.ndarray, p: MorphologyParams):
        self.vox, self.p = vox, p
        self.organs: list[Organ] = []
        self.boxes: list[list[tuple[np.ndarray, np.ndarray]]] = []
        hx, hy, hz = p.head_size
        self.head_box = (np.array([-hx / 2, -hy / 2, 0.0]), np.array([hx / 2, hy / 2, hz]))
        self.bounds = skeleton_head_bounds(vox, p)
        self.repairs = {
            "organs_collision": 0,
            "organs_gripper": 0,
            "organs_size": 0,
            "organs_limit": 0,
        }

    def _hits_skeleton(self, lo: np.ndarray, hi: np.ndarray, eps=1e-4) -> bool:
        s, h = self.p.voxel_size, self.p.half_extent
        # voxel (a, b, c) spans [(a-h-0.5)s, (a-h+0.5)s] in x,y and [c s, (c+1) s] in z
        lo_i = np.floor((lo[:2] + eps) / s + 0.5).astype(int) + h
        hi_i = np.ceil((hi[:2] - eps) / s + 0.5).astype(int) + h - 1
        lo_k = int(np.floor((lo[2] + eps) / s))
        hi_k = int(np.ceil((hi[2] - eps) / s)) - 1
        lo_i, hi_i = np.clip(lo_i, 0, self.p.n - 1), np.clip(hi_i, -1, self.p.n - 1)
        lo_k, hi_k = max(lo_k, 0), min(hi_k, self.p.n - 1)
        if hi_i[0] < lo_i[0] or hi_i[1] < lo_i[1] or hi_k < lo_k:
            return False
        return bool(self.vox[lo_i[0]:hi_i[0] + 1, lo_i[1]:hi_i[1] + 1, lo_k:hi_k + 1].any())

    def _collides(self, boxes, carrier: int | None) -> bool:
        for lo, hi in boxes:
            if carrier is None and self._hits_skeleton(lo, hi):
                return True
            if boxes_overlap(lo, hi, *self.head_box):
                return True
            for k, other in enumerate(self.boxes):
                if k == carrier:
                    continue
                if any(boxes_overlap(lo, hi, olo, ohi) for olo, ohi in other):
                    return True
            if carrier is not None and self._hits_skeleton(lo, hi):
                return True
        return False

    def _gripper_blocked(self, organ: Organ, boxes, carrier: int | None) -> bool:
        """
        Whether the gripper proxy touches the skeleton, the head or an accepted organ.

        As ORG isGripperCollision:397-415 (skeleton + head, then every organ not removed); the
        joint carrying a leg organ is what the organ is pressed onto, so it is not an obstacle.
        """
        lo, hi = gripper_envelope(organ, boxes, self.p)
        if self._hits_skeleton(lo, hi) or boxes_overlap(lo, hi, *self.head_box):
            return True
        return any(
            boxes_overlap(lo, hi, olo, ohi)
            for k, other in enumerate(self.boxes)
            if k != carrier
            for olo, ohi in other
        )

    def _grown_bounds(self, boxes):
        lo = np.minimum(self.bounds[0], np.min([b[0] for b in boxes], axis=0))
        hi = np.maximum(self.bounds[1], np.max([b[1] for b in boxes], axis=0))
        return lo, hi

    def try_add(self, organ: Organ, carrier: int | None = None) -> int | None:
        parts = organ_parts(organ, self.p)
        boxes = [(pt.centre - pt.half_extents(), pt.centre + pt.half_extents()) for pt in parts]
        if self._collides(boxes, carrier):
            return self._reject("organs_collision")
        if self.p.gripper_access and self._gripper_blocked(organ, boxes, carrier):
            return self._reject("organs_gripper")
        bounds = self._grown_bounds(boxes)
        if np.any(bounds[1] - bounds[0] > self.p.size_limit + 1e-9):
            return self._reject("organs_size")
        self.organs.append(organ)
        self.boxes.append(boxes)
        self.bounds = bounds
        return len(self.organs) - 1

    def _reject(self, rule: str):
        self.repairs[rule] += 1
        return None


def decode_body(cppn: Cppn, p: MorphologyParams | None = None) -> Body:
    """
    Decode a body CPPN into a :class:`Body`.

    Always buildable: the repair keeps the base ring.
    """
    p = p or MorphologyParams()
    h, n = p.half_extent, p.n
    idx = np.arange(n) - h
    grid = np.stack(np.meshgrid(idx, idx, idx, indexing="ij"), axis=-1).reshape(-1, 3)
    out = np.asarray(cppn(cppn_inputs(grid, p.skeleton_input_divisor)))
    if out.ndim != 2 or out.shape[1] != 6:
        raise ValueError(f"body CPPN must give 6 outputs per voxel, got shape {out.shape}")
    raw = (out[:, 0] > p.skeleton_threshold).reshape(n, n, n)
    vox, repairs = repair_skeleton(raw, p)

    sites = surface_sites(vox, p)
    placer = _Placer(vox, p)
    head_count = head_joints = 0
    if sites:
        s_comp, s_roll = _organ_query(cppn, np.array([s[:3] for s in sites], float), p)
    s = p.voxel_size
    for si, (i, j, k, dx, dy) in enumerate(sites):
        if head_count >= p.head_slots or len(placer.organs) >= p.max_organs:
            placer.repairs["organs_limit"] += len(sites) - si
            break
        comp = s_comp[si]
        kind = int(np.argmax(comp))
        if comp[kind] <= p.organ_threshold:
            continue
        if kind == JOINT and head_joints >= p.max_head_joints:
            placer.repairs["organs_limit"] += 1
            continue
        mount = (i * s + dx * s / 2, j * s + dy * s / 2, (k + h + 0.5) * s)
        organ = Organ(
            kind, mount, (float(dx), float(dy), 0.0), float(s_roll[si]) * p.orientation_range
        )
        idx_new = placer.try_add(organ)
        if idx_new is None:
            continue
        head_count += 1
        if kind == JOINT:
            head_joints += 1
            _grow_leg(cppn, placer, idx_new, p)
    repairs.update(placer.repairs)
    return Body(voxels=vox, organs=tuple(placer.organs), params=p, repairs=repairs)


def _grow_leg(cppn: Cppn, placer: _Placer, joint_idx: int, p: MorphologyParams) -> None:
    """
    Query the faces of the joint's end cuboid.

    The strongest organ output places one organ (a joint daisy-chains one more component); a joint
    placed there grows the leg further.
    """
    while True:
        joint = placer.organs[joint_idx]
        if len(placer.organs) >= p.max_organs:
            placer.repairs["organs_limit"] += 1
            return
        faces = cuboid_faces(joint, p)
        pts = np.array([c for c, _ in faces])
        s, h = p.voxel_size, p.half_extent
        idx_coords = np.column_stack([pts[:, 0] / s, pts[:, 1] / s, pts[:, 2] / s - h - 0.5])
        comp, roll = _organ_query(cppn, idx_coords, p)
        f, kind = np.unravel_index(int(np.argmax(comp)), comp.shape)
        if comp[f, kind] <= p.organ_threshold:
            return
        if kind == JOINT and joint.depth + 1 >= p.max_chain_depth:
            # the chain is as long as the dimension limit allows: take the best non-joint organ
            comp2 = comp.copy()
            comp2[:, JOINT] = -np.inf
            f, kind = np.unravel_index(int(np.argmax(comp2)), comp2.shape)
            if comp2[f, kind] <= p.organ_threshold:
                placer.repairs["organs_limit"] += 1
                return
        centre, normal = faces[f]
        organ = Organ(
            int(kind),
            tuple(float(v) for v in centre),
            tuple(float(v) for v in normal),
            float(roll[f]) * p.orientation_range,
            parent=joint_idx,
            depth=joint.depth + 1,
        )
        new = placer.try_add(organ, carrier=joint_idx)
        if new is None or organ.kind != JOINT:
            return
        joint_idx = new
