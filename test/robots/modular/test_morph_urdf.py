"""
URDF export of modular bodies.

Loads in pybullet with the links, joints and masses of the body.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest

from thymio_adapt.robots.modular import (
    CASTER,
    JOINT,
    SENSOR,
    WHEEL,
    MorphologyParams,
    body_to_urdf,
    decode_body,
    expected_inertials,
)
from thymio_adapt.robots.modular.urdf import merge_voxels

H = MorphologyParams().half_extent


def mixed_cppn(x):
    """
    Plate skeleton.

    Organ type by the side of the body: wheels +-y, sensors +x, joints/legs -x, casters.
    """
    i, j, k = (np.rint(x[:, a]) for a in range(3))
    out = np.full((len(x), 6), -1.0)
    out[:, 0] = np.where((k <= -4) & (np.abs(i) <= 4) & (np.abs(j) <= 3), 1.0, -1.0)
    out[:, 1] = np.where(np.abs(x[:, 1]) > 2.75, 0.9, 0.0)  # wheel
    out[:, 2] = np.where(x[:, 0] > 3.5, 0.8, 0.0)  # sensor
    out[:, 3] = np.where(x[:, 0] < -3.5, 0.8, 0.0)  # joint
    out[:, 4] = np.where(np.abs(x[:, 0]) < 1.5, 0.5, 0.0)  # caster
    out[:, 5] = 0.3
    return out


@pytest.fixture(scope="module")
def body():
    b = decode_body(mixed_cppn, MorphologyParams(size_limit=1.0))  # one 4-segment leg: 0.56 m
    assert all(b.count(k) > 0 for k in (WHEEL, SENSOR, JOINT)), b.summary()
    return b


def test_merged_boxes_cover_exactly_the_voxels(body):
    cover = np.zeros_like(body.voxels)
    for lo, hi in merge_voxels(body.voxels):
        assert not cover[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].any()
        cover[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = True
    assert np.array_equal(cover, body.voxels)
    assert len(merge_voxels(body.voxels)) < body.n_voxels


def test_urdf_is_well_formed(body):
    root = ET.fromstring(body_to_urdf(body))
    links = {ln.get("name") for ln in root.findall("link")}
    joints = root.findall("joint")
    assert len(links) == 1 + len(body.organs) and len(joints) == len(body.organs)
    children = [j.find("child").get("link") for j in joints]
    assert len(set(children)) == len(children) and "base" not in children  # a tree rooted at base


def test_urdf_round_trip_in_pybullet(body, tmp_path):
    path = tmp_path / "body.urdf"
    path.write_text(body_to_urdf(body))
    cid = pb.connect(pb.DIRECT)
    try:
        uid = pb.loadURDF(str(path), flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = pb.getNumJoints(uid, physicsClientId=cid)
        assert n == len(body.organs)
        expected = expected_inertials(body)
        assert pb.getDynamicsInfo(uid, -1, physicsClientId=cid)[0] == pytest.approx(
            expected["base"][0], rel=1e-4
        )
        kinds = {}
        for j in range(n):
            info = pb.getJointInfo(uid, j, physicsClientId=cid)
            name = info[12].decode()
            kinds[name.split("_")[0]] = kinds.get(name.split("_")[0], set()) | {info[2]}
            mass = pb.getDynamicsInfo(uid, j, physicsClientId=cid)[0]
            assert mass == pytest.approx(expected[name][0], rel=1e-4)
            if name.startswith("leg_"):
                assert info[8] == pytest.approx(-body.params.joint_range, abs=1e-4)
        assert kinds["wheel"] == {pb.JOINT_REVOLUTE} and kinds["leg"] == {pb.JOINT_REVOLUTE}
        assert kinds["sensor"] == {pb.JOINT_FIXED}
        total = sum(pb.getDynamicsInfo(uid, j, physicsClientId=cid)[0] for j in range(-1, n))
        p = body.params
        organ_mass = (
            body.count(WHEEL) * p.wheel_mass
            + body.count(SENSOR) * p.sensor_mass
            + body.count(JOINT) * (p.joint_mass + p.cuboid_mass)
            + body.count(CASTER) * p.caster_mass
        )
        assert total == pytest.approx(
            p.skeleton_mass(body.n_voxels) + p.head_mass + organ_mass, rel=1e-4
        )
    finally:
        pb.disconnect(cid)
