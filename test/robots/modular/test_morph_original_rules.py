"""
Seed 002 body decoding rules taken from AREFramework.

Raw CPPN coordinates, the gripper-access test and the 0.55 m size limit
(robots/modular/constants.py says where each comes from).
"""

import dataclasses
import random

import numpy as np

from thymio_adapt.robots.modular import SENSOR, WHEEL, MorphologyParams, decode_body
from thymio_adapt.robots.modular.geometry import body_bounds, gripper_envelope, organ_parts

P = MorphologyParams()
S = P.voxel_size


def cppn(skeleton=None, organ=None, orient=None):
    """CPPN from python functions of the (x, y, z, d) inputs."""

    def f(x):
        out = np.full((len(x), 6), -1.0)
        if skeleton is not None:
            out[:, 0] = skeleton(x)
        if organ is not None:
            out[:, 1:5] = organ(x)
        out[:, 5] = 0.0 if orient is None else orient(x)
        return out

    return f


def only(kind, where):
    """Organ outputs: ``kind`` where ``where(x)``, nothing (all below the threshold) elsewhere."""

    def f(x):
        out = np.full((len(x), 4), -1.0)
        out[where(x), kind] = 0.9
        return out

    return f


def parts_boxes(o, p=P):
    return [
        (pt.centre - pt.half_extents(), pt.centre + pt.half_extents()) for pt in organ_parts(o, p)
    ]


# --- raw coordinates ----------------------------------------------------------------------------


def test_skeleton_query_gets_the_raw_voxel_indices():
    calls = []

    def rec(x):
        calls.append(np.array(x))
        return np.full((len(x), 6), -1.0)

    decode_body(rec)
    first = calls[0]
    assert first.shape == (P.n**3, 4)
    assert set(np.unique(first[:, :3])) == set(range(-P.half_extent, P.half_extent + 1))
    assert np.allclose(first[:, 3], np.linalg.norm(first[:, :3], axis=1))
    calls.clear()
    decode_body(rec, dataclasses.replace(P, skeleton_input_divisor=5.0))
    assert np.isclose(np.abs(calls[0][:, :3]).max(), 1.0)


def test_raw_inputs_change_the_body():
    # filled where the first input >= 4: raw indices give two extra columns of voxels on the +x
    # side, inputs scaled to [-1, 1] never reach 4 (only the base ring remains)
    f = cppn(skeleton=lambda x: np.where((x[:, 0] >= 4) & (x[:, 2] <= -5), 1.0, -1.0))
    raw = decode_body(f)
    scaled = decode_body(f, dataclasses.replace(P, skeleton_input_divisor=5.0))
    idx = np.argwhere(raw.voxels) - P.half_extent
    extra = int((idx[:, 0] >= 4).sum())
    assert extra >= 18 and raw.n_voxels == scaled.n_voxels + extra
    assert not ((np.argwhere(scaled.voxels) - P.half_extent)[:, 0] >= 4).any()


def test_organ_type_query_raw_by_default_scaled_on_request():
    organ = only(SENSOR, lambda x: x[:, 0] > 2.5)
    raw = decode_body(cppn(organ=organ))
    assert raw.count(SENSOR) >= 1 and all(o.mount[0] > 0.05 for o in raw.organs)
    scaled = decode_body(cppn(organ=organ), dataclasses.replace(P, organ_input_divisor=5.0))
    assert scaled.organs == ()  # x / 5 never exceeds 2.5


def test_orientation_query_gets_raw_rounded_indices_whatever_the_organ_scaling():
    for div in (1.0, 5.0):
        body = decode_body(
            cppn(
                organ=lambda x: np.tile([0.0, 0.9, 0.0, 0.0], (len(x), 1)),
                orient=lambda x: x[:, 1] / 5.0,
            ),
            dataclasses.replace(P, organ_input_divisor=div),
        )
        assert body.organs
        for o in body.organs:
            j = round((o.mount[1] - o.normal[1] * S / 2) / S)  # the site voxel's y index
            assert np.isclose(o.roll, j / 5.0 * P.orientation_range)


def test_random_genomes_decode_differently_with_raw_inputs():
    import neat

    from thymio_adapt.robots.modular import CompiledCppn
    from thymio_adapt.studies.seed002.config import dles_config
    from thymio_adapt.studies.seed002.genome import dual_to_dict, outer_config

    cfg = dles_config()
    random.seed(3)
    pop = neat.Population(outer_config(cfg.neat, 30))
    params = MorphologyParams.from_config(cfg.body)
    scaled = dataclasses.replace(params, skeleton_input_divisor=5.0, organ_input_divisor=5.0)
    changed = 0
    for g in pop.population.values():
        c = CompiledCppn.from_dict(dual_to_dict(g)["body"], 4, 6)
        a, b = decode_body(c, params), decode_body(c, scaled)
        changed += not np.array_equal(a.voxels, b.voxels) or a.descriptor() != b.descriptor()
    assert changed >= 15


def test_config_fields_reach_the_decoder_defaults_being_the_original():
    from thymio_adapt.studies.seed002.config import DlesBodyConfig

    p = MorphologyParams.from_config(DlesBodyConfig())
    assert (p.skeleton_input_divisor, p.organ_input_divisor) == (1.0, 1.0)
    assert p.gripper_access and p.size_limit == 0.55
    q = MorphologyParams.from_config(DlesBodyConfig(gripper_access=False, size_limit=2.0))
    assert not q.gripper_access and q.size_limit == 2.0


# --- gripper access -----------------------------------------------------------------------------


def _tower(x):
    """Bottom layer: a tower row at i = 5 one empty voxel beyond the ring, joined at (4, 4)."""
    i, j, k = (np.rint(x[:, a]) for a in range(3))
    bottom = k == -5
    return np.where(bottom & ((i == 5) | ((i == 4) & (j == 4))), 1.0, -1.0)


def _ring_front_sensors(body):
    """Sensors on the ring's +x face in front of the tower (|j| <= 2)."""
    return [
        o
        for o in body.organs
        if o.kind == SENSOR
        and o.normal[0] > 0
        and np.isclose(o.mount[0], 3.5 * S)
        and abs(o.mount[1]) <= 2 * S + 1e-9
    ]


def test_gripper_blocked_by_skeleton_in_front_of_the_slot():
    # a thin sensor fits the one-voxel gap between ring and tower; the gripper behind it does not
    p = dataclasses.replace(P, sensor_depth=0.01, head_slots=16, max_organs=16)
    f = cppn(skeleton=_tower, organ=only(SENSOR, lambda x: x[:, 0] > 2.5))
    free = decode_body(f, dataclasses.replace(p, gripper_access=False))
    assert _ring_front_sensors(free)  # nothing but the gripper test removes them
    body = decode_body(f, p)
    assert _ring_front_sensors(body) == [] and body.repairs["organs_gripper"] >= 2
    # the test is about reach: a gripper shorter than the gap leaves them in place
    short = decode_body(f, dataclasses.replace(p, gripper_reach=0.015))
    assert _ring_front_sensors(short)


def _wheel_sensor_wheel(x):
    """On the ring's +x face, bottom layer: wheels at j = -2 and 2, a sensor at j = 0 between."""
    out = np.full((len(x), 4), -1.0)
    i, j, k = (np.rint(x[:, a]) for a in range(3))
    face = (i == 3) & (k == -5)
    out[face & (np.abs(j) == 2), WHEEL] = 0.9
    out[face & (j == 0), SENSOR] = 0.9
    return out


def test_gripper_blocked_by_an_organ_placed_before():
    # the wheel's disc overhangs the sensor's slot without touching the sensor; the gripper
    # pressing the sensor in would hit it (assembled in decoding order, the wheel is there first)
    f = cppn(organ=_wheel_sensor_wheel)
    free = decode_body(f, dataclasses.replace(P, gripper_access=False))
    assert free.count(SENSOR) == 1 and free.count(WHEEL) == 2
    body = decode_body(f)
    assert body.count(SENSOR) == 0 and body.count(WHEEL) == 2
    assert body.repairs["organs_gripper"] == 1
    # every accepted organ's gripper box is free of the organs accepted before it
    for b in (body, decode_body(cppn(skeleton=_plate, organ=_mixed))):
        for n, o in enumerate(b.organs):
            lo, hi = gripper_envelope(o, parts_boxes(o), P)
            for prev in b.organs[:n]:
                if o.parent >= 0 and prev is b.organs[o.parent]:
                    continue
                for plo, phi in parts_boxes(prev):
                    assert not (np.all(lo < phi - 1e-4) and np.all(plo < hi - 1e-4))


def _mixed(x):
    return np.column_stack(
        [np.sin(x[:, 0]), np.cos(x[:, 1]), np.sin(x[:, 2] + x[:, 0]), -np.cos(x[:, 0])]
    )


def test_gripper_envelope_starts_at_the_mount_and_reaches_out():
    body = decode_body(cppn(organ=only(WHEEL, lambda x: x[:, 0] > 2.5)))
    o = next(o for o in body.organs if o.normal[0] > 0)
    p = dataclasses.replace(P, gripper_clearance=0.005)
    lo, hi = gripper_envelope(o, parts_boxes(o), p)
    assert np.isclose(lo[0], o.mount[0]) and np.isclose(hi[0], o.mount[0] + p.gripper_reach)
    plo = np.min([b[0] for b in parts_boxes(o)], axis=0)
    phi = np.max([b[1] for b in parts_boxes(o)], axis=0)
    assert np.allclose(lo[1:], plo[1:] - 0.005) and np.allclose(hi[1:], phi[1:] + 0.005)


# --- size limit ---------------------------------------------------------------------------------


def _plate(x):
    i, j, k = (np.rint(x[:, a]) for a in range(3))
    return np.where((k <= -4) & (np.abs(i) <= 4) & (np.abs(j) <= 4), 1.0, -1.0)


def test_size_limit_removes_the_organ_that_makes_the_body_too_large():
    f = cppn(skeleton=_plate, organ=lambda x: np.tile([0.0, 0.0, 0.9, 0.0], (len(x), 1)))
    big = decode_body(f, dataclasses.replace(P, size_limit=1e9))
    lo, hi = body_bounds(big)
    assert (hi - lo).max() > 0.55  # legs of 4 segments on both sides reach beyond it
    body = decode_body(f)
    lo, hi = body_bounds(body)
    assert (hi - lo).max() <= 0.55 + 1e-9
    assert body.repairs["organs_size"] >= 1
    # organs are removed, the body is kept: same skeleton, the other legs still there
    assert np.array_equal(body.voxels, big.voxels) and len(body.organs) >= len(big.organs) - 2
    tighter = decode_body(f, dataclasses.replace(P, size_limit=0.40))
    lo, hi = body_bounds(tighter)
    assert (hi - lo).max() <= 0.40 + 1e-9 and len(tighter.organs) < len(body.organs)


def test_body_bounds_enclose_every_part_and_voxel():
    f = cppn(
        skeleton=lambda x: np.sin(0.8 * x[:, 0]) + np.cos(0.6 * x[:, 1]) - 0.3 * x[:, 2],
        organ=_mixed,
    )
    body = decode_body(f)
    lo, hi = body_bounds(body)
    c = body.voxel_centres()
    assert np.all(c - S / 2 >= lo - 1e-9) and np.all(c + S / 2 <= hi + 1e-9)
    for o in body.organs:
        for plo, phi in parts_boxes(o):
            assert np.all(plo >= lo - 1e-9) and np.all(phi <= hi + 1e-9)
    assert lo[2] < 0 or not (body.wheels or body.casters)  # wheels hang below the skeleton
