"""
Seed 002 body decoding.

Hand-made CPPNs into known bodies (skeleton, repair, organs, limits, legs).
"""

import math

import numpy as np
import pytest

from thymio_adapt.robots.modular import (
    JOINT,
    SENSOR,
    WHEEL,
    MorphologyParams,
    decode_body,
    descriptor_code,
    descriptor_index,
    diversity,
    N_BODY_PLANS,
)
from thymio_adapt.robots.modular.decode import base_ring, head_column, repair_skeleton
from thymio_adapt.robots.modular.geometry import boxes_overlap, organ_parts

P = MorphologyParams()
H = P.half_extent


def cppn(skeleton=None, organ=None, orient=0.0):
    """CPPN from python functions of the (x, y, z, d) inputs (raw voxel indices, the default)."""

    def f(x):
        out = np.full((len(x), 6), -1.0)
        if skeleton is not None:
            out[:, 0] = skeleton(x)
        if organ is not None:
            out[:, 1:5] = organ(x)
        out[:, 5] = orient
        return out

    return f


def PLATE(x):
    """Two bottom layers, 9 x 9 voxels around the head."""
    i, j, k = (np.rint(x[:, a]) for a in range(3))
    return np.where((k <= -4) & (np.abs(i) <= 4) & (np.abs(j) <= 4), 1.0, -1.0)


def idx_grid():
    idx = np.arange(P.n) - H
    return np.meshgrid(idx, idx, idx, indexing="ij")


def test_empty_cppn_gives_the_base_ring_only():
    body = decode_body(cppn())
    assert np.array_equal(body.voxels, base_ring(P))
    assert body.n_voxels == 24 and body.organs == ()


def test_skeleton_is_the_positive_region_minus_the_head_slot():
    # a slab of the two bottom layers, |x| <= 4
    body = decode_body(
        cppn(
            skeleton=lambda x: np.where((x[:, 2] <= -4) & (np.abs(x[:, 0]) <= 4), 1.0, -1.0)
        )
    )
    i, j, k = idx_grid()
    expected = ((k <= -4) & (np.abs(i) <= 4)) | base_ring(P)
    expected &= ~head_column(P)
    assert np.array_equal(body.voxels, expected)
    assert body.repairs["voxels_disconnected"] == 0 and body.repairs["voxels_overhang"] == 0


def test_repair_removes_disconnected_regions_and_overhangs():
    i, j, k = idx_grid()
    raw = np.zeros((P.n,) * 3, bool)
    raw |= (i == 5) & (np.abs(j) <= 1) & (k == -5)  # on the bed, not touching the base: removed
    raw |= (i == -3) & (j == 0) & (k >= -5)  # a column on the ring: supported, kept
    raw |= (i == -3) & (j == 0) & (k == 5)
    raw |= (i <= -4) & (j == 0) & (k == 0)  # a 2-voxel arm off the column: the outer one overhangs
    vox, rep = repair_skeleton(raw, P)
    assert not vox[(i == 5) & (np.abs(j) <= 1)].any()
    assert vox[(i == -3) & (j == 0)].all()
    assert vox[(i == -4) & (j == 0) & (k == 0)].all()  # 45 deg support from the column
    assert not vox[(i == -5) & (j == 0) & (k == 0)].any()
    assert rep["voxels_disconnected"] >= 3 and rep["voxels_overhang"] >= 1
    # every kept voxel above the first layer has support below (no unprintable overhang)
    for a, b, c in np.argwhere(vox):
        if c > 0:
            assert vox[max(a - 1, 0):a + 2, max(b - 1, 0):b + 2, c - 1].any()


def test_organs_follow_the_highest_output_and_sit_on_the_surface():
    def sensors_front_wheels_else(x):
        out = np.zeros((len(x), 4))
        out[:, WHEEL] = 0.5
        out[:, SENSOR] = np.where(x[:, 0] > 2.5, 0.9, 0.1)  # sensors on the +x side
        return out

    body = decode_body(cppn(organ=sensors_front_wheels_else, orient=0.5))
    assert body.organs and len(body.organs) <= P.head_slots
    for o in body.organs:
        assert o.kind == (SENSOR if o.mount[0] > 0.05 else WHEEL)
        assert math.isclose(o.roll, 0.5 * P.orientation_range)
        # mounted on an outward face of the ring (|x| or |y| = 3.5 voxels)
        assert math.isclose(
            max(abs(o.mount[0]), abs(o.mount[1])), 3.5 * P.voxel_size, rel_tol=1e-9
        )
    assert body.count(SENSOR) >= 1 and body.count(WHEEL) >= 1


def test_no_organ_where_every_output_is_below_the_threshold():
    body = decode_body(cppn(organ=lambda x: np.full((len(x), 4), -0.3)))
    assert body.organs == ()


def test_colliding_organs_are_removed():
    body = decode_body(
        cppn(organ=lambda x: np.tile([0.9, 0, 0, 0], (len(x), 1)))
    )  # wheels everywhere
    assert body.repairs["organs_collision"] > 0
    boxes = []
    for o in body.organs:
        boxes.append(
            [
                (pt.centre - pt.half_extents(), pt.centre + pt.half_extents())
                for pt in organ_parts(o, P)
            ]
        )
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            assert not any(boxes_overlap(*x, *y) for x in boxes[a] for y in boxes[b])


def test_head_takes_at_most_8_organs():
    big = MorphologyParams(head_slots=8)
    body = decode_body(
        cppn(skeleton=PLATE, organ=lambda x: np.tile([0.0, 0.9, 0, 0], (len(x), 1))), big
    )  # sensors
    assert body.count(SENSOR) == 8
    few = decode_body(
        cppn(skeleton=PLATE, organ=lambda x: np.tile([0.0, 0.9, 0, 0], (len(x), 1))),
        MorphologyParams(head_slots=3),
    )
    assert few.count(SENSOR) == 3


def test_joints_grow_multi_segment_legs_within_the_limits():
    body = decode_body(
        cppn(skeleton=PLATE, organ=lambda x: np.tile([0.0, 0.0, 0.9, 0.0], (len(x), 1)))
    )  # joints everywhere
    head = [o for o in body.organs if o.parent == -1]
    assert len(head) <= 8 and sum(o.kind == JOINT for o in head) <= P.max_head_joints
    assert len(body.organs) <= 16
    children = {}
    for i, o in enumerate(body.organs):
        if o.parent >= 0:
            assert body.organs[o.parent].kind == JOINT
            children.setdefault(o.parent, []).append(i)
            assert o.depth == body.organs[o.parent].depth + 1 <= P.max_chain_depth
    assert all(len(v) <= P.organs_per_joint for v in children.values())
    assert max(o.depth for o in body.organs) >= 2  # legs of several segments


def test_organ_limit_16_in_total():
    small = MorphologyParams(max_organs=5)
    body = decode_body(
        cppn(skeleton=PLATE, organ=lambda x: np.tile([0.0, 0.0, 0.9, 0.0], (len(x), 1))), small
    )
    assert len(body.organs) == 5


def test_nan_outputs_are_repaired_not_a_crash():
    body = decode_body(lambda x: np.full((len(x), 6), np.nan))
    assert body.n_voxels == 24


def test_descriptor_code_and_diversity():
    # the paper prints "014A" for this example, a typo: digits are [wheels, sensors, joints,
    # casters]
    assert descriptor_code((1, 2, 5, 10)) == "125A"
    assert descriptor_code((0, 1, 4, 10)) == "014A"
    assert descriptor_code((16, 0, 0, 16)) == "G00G"
    assert descriptor_index((0, 0, 0, 1)) == 1 and descriptor_index((1, 0, 0, 0)) == 17**3
    assert N_BODY_PLANS == 83521
    assert diversity([(1, 2, 5, 10), (1, 2, 5, 10), (0, 0, 0, 0)]) == pytest.approx(2 / 83521)
    with pytest.raises(ValueError):
        descriptor_code((17, 0, 0, 0))


def test_decoding_is_fast():
    import time

    f = cppn(
        skeleton=lambda x: np.sin(4 * x[:, 0]) + np.cos(3 * x[:, 1]) - x[:, 2],
        organ=lambda x: np.column_stack([np.sin(5 * x[:, 0]), x[:, 1], x[:, 2], -x[:, 0]]),
    )
    t = time.perf_counter()
    for _ in range(5):
        decode_body(f)
    assert (time.perf_counter() - t) / 5 < 0.5
