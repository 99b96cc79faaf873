"""Derived relations on hand-made scenes: orientation classes and what rests on what."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogmodel.scene import Block, Pose, Scene, relations
from cogmodel.scene.planar import contact


def _leaning(name: str, base_x: float, support_face_x: float, towards: int) -> Block:
    """A 10 x 5 cm block pivoting on its bottom corner nearer the support, its top corner on the
    vertical face at x = support_face_x."""
    h, w = 0.10, 0.05
    pivot_x = base_x + towards * w / 2
    t = math.asin(abs(support_face_x - pivot_x) / h)
    angle = -towards * t
    # Centre: rotate the local offset of the centre from the pivot corner.
    local = np.array([-towards * w / 2, h / 2])
    c, s = math.cos(angle), math.sin(angle)
    centre = np.array([pivot_x, 0.0]) + np.array([[c, -s], [s, c]]) @ local
    return Block(name, "blue", Pose(float(centre[0]), float(centre[1]), angle))


def test_tower_and_lying_block() -> None:
    scene = Scene(
        "t",
        (
            Block("R", "red", Pose(0.0, 0.05)),
            Block("Y", "yellow", Pose(0.02, 0.125, math.pi / 2)),
            Block("B", "blue", Pose(0.04, 0.20)),
        ),
    )
    rel = relations(scene)
    assert [rel.orientation(n) for n in "RYB"] == ["upright", "lying", "upright"]
    assert rel.rests_on("R") == ("table",)
    assert rel.rests_on("Y") == ("R",)
    assert rel.rests_on("B") == ("Y",)
    assert rel.supported_by("R") == ("Y",)


def test_blocks_side_by_side_do_not_rest_on_each_other() -> None:
    scene = Scene("s", (Block("R", "red", Pose(0.0, 0.05)), Block("Y", "yellow", Pose(0.05, 0.05))))
    rel = relations(scene)
    assert rel.rests_on("R") == ("table",)
    assert rel.rests_on("Y") == ("table",)


def test_leaning_block_rests_on_table_and_support() -> None:
    upright = Block("Y", "yellow", Pose(0.0, 0.05))
    lean = _leaning("B", 0.07, 0.025, towards=-1)  # leans to the left onto Y's right face
    scene = Scene("l", (upright, lean))
    rel = relations(scene)
    assert rel.orientation("B") == "tilted"
    assert lean.pose.angle > 0  # top towards -x is a positive angle
    assert rel.rests_on("B") == ("table", "Y")
    assert rel.rests_on("Y") == ("table",)
    assert rel.max_penetration()[0] < 1e-4


def test_bridge_rests_on_both_supports() -> None:
    scene = Scene(
        "b",
        (
            Block("R", "red", Pose(-0.0375, 0.05)),
            Block("Y", "yellow", Pose(0.0375, 0.05)),
            Block("B", "blue", Pose(0.0, 0.125, math.pi / 2)),
        ),
    )
    assert relations(scene).rests_on("B") == ("R", "Y")


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, "upright"),
        (math.pi, "upright"),
        (math.pi / 2, "lying"),
        (-math.pi / 2, "lying"),
        (math.radians(25), "tilted"),
        (math.radians(-60), "tilted"),
        (math.radians(5), "upright"),
    ],
)
def test_orientation_classes(angle: float, expected: str) -> None:
    scene = Scene("o", (Block("R", "red", Pose(0.0, 0.2, angle)),))
    assert relations(scene).orientation("R") == expected


def test_contact_gap_and_penetration() -> None:
    a = Block("A", "red", Pose(0.0, 0.05)).corners()
    above = Block("B", "red", Pose(0.0, 0.153)).corners()
    sunk = Block("C", "red", Pose(0.0, 0.148)).corners()
    c = contact(above, a)
    assert c.gap == pytest.approx(0.003)
    assert c.normal == pytest.approx((0.0, 1.0))
    assert contact(sunk, a).gap == pytest.approx(-0.002)
