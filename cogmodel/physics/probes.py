"""Hand-made scenes with a known verdict, for calibrating the threshold and testing engines.

Each probe isolates one way a stack stands or falls (resting contact, overhang, leaning, a
counterweight, a held block); :data:`PROBES` lists them with the verdict physics demands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cogmodel.scene import DEFAULT_SIZE, Block, Pose, Scene

H, W = DEFAULT_SIZE[0], DEFAULT_SIZE[1]
#: A lean past the tipping angle atan(W / H) = 0.46 rad: such a block falls unless supported.
LEAN = 0.6


def scene(*poses: tuple[float, float, float], id: str = "probe") -> Scene:
    """Default blocks named A, B, C, ... at planar poses (x, z, angle)."""
    names = "ABCDEFGH"[: len(poses)]
    return Scene(id, tuple(Block(n, "red", Pose(*p)) for n, p in zip(names, poses, strict=True)))


def tilted_pose(angle: float) -> tuple[float, float, float]:
    """A block at ``angle`` standing on its lowest corner on the table, centred at x = 0."""
    corners = Block("T", "red", Pose(0.0, 0.0, angle)).corners()
    return 0.0, float(-corners[:, 1].min()), angle


def leaning_pose(face_x: float, angle: float = LEAN) -> tuple[float, float, float]:
    """A block on the table at ``angle`` whose upper corner touches a vertical face at ``face_x``
    (from the right for a positive angle, from the left for a negative one)."""
    corners = Block("L", "red", Pose(0.0, 0.0, angle)).corners()
    top = corners[np.argmin(corners[:, 0])] if angle > 0 else corners[np.argmax(corners[:, 0])]
    return float(face_x - top[0]), float(-corners[:, 1].min()), angle


def a_frame_poses(angle: float = 0.5) -> tuple[tuple[float, float, float], ...]:
    """Two blocks on the table leaning on each other top corner to top corner, meeting at x = 0
    (an upside-down V, as in the paper's configuration 7); ``angle`` > 0 is the lean of each."""
    corners = Block("L", "red", Pose(0.0, 0.0, -angle)).corners()
    top_right = corners[2]  # local (+w/2, +h/2): the corner that meets the other block's
    x, z = float(-top_right[0]), float(-corners[:, 1].min())
    return (x, z, -angle), (-x, z, angle)


UPRIGHT = scene((0.0, H / 2, 0.0))
LYING = scene((0.0, W / 2, math.pi / 2))
TOWER = scene((0.0, H / 2, 0.0), (0.0, 1.5 * H, 0.0), (0.0, 2.5 * H, 0.0))
#: B stands on A but sticks out by 3 cm, more than half its width: its centre is past A's edge.
OVERHANG = scene((0.0, H / 2, 0.0), (0.03, 1.5 * H, 0.0))
#: A upright, B leaning on A's right face.
LEANING = scene((0.0, H / 2, 0.0), leaning_pose(W / 2))
#: A upright; B lying across its top, centre 1 cm past A's right edge; C upright on B's left end
#: as the counterweight (the centre of B and C together lies 5 mm inside A's edge).
CANTILEVER = scene((0.0, H / 2, 0.0), (0.035, H + W / 2, math.pi / 2), (0.005, H + W + H / 2, 0.0))
A_FRAME = scene(*a_frame_poses())
#: A lifted 10 cm off the table with B on top (stands only while a hand holds A).
LIFTED = scene((0.0, H / 2 + 0.1, 0.0), (0.0, 1.5 * H + 0.1, 0.0))


@dataclass(frozen=True)
class Probe:
    name: str
    scene: Scene
    held: frozenset[str]
    stable: bool


PROBES: tuple[Probe, ...] = (
    Probe("upright", UPRIGHT, frozenset(), True),
    Probe("lying", LYING, frozenset(), True),
    Probe("tower of 3", TOWER, frozenset(), True),
    Probe("leaning", LEANING, frozenset(), True),
    Probe("cantilever", CANTILEVER, frozenset(), True),
    Probe("A-frame", A_FRAME, frozenset(), True),
    Probe("lifted, held", LIFTED, frozenset("A"), True),
    Probe("tilted alone", scene(tilted_pose(LEAN)), frozenset(), False),
    Probe("overhang", OVERHANG, frozenset(), False),
    Probe("leaning, support removed", LEANING.without("A"), frozenset(), False),
    Probe("cantilever, no counterweight", CANTILEVER.without("C"), frozenset(), False),
    Probe("A-frame, one side removed", A_FRAME.without("B"), frozenset(), False),
    Probe("lifted, let go", LIFTED, frozenset(), False),
    Probe(
        "tower, top 3 cm off",
        scene((0.0, H / 2, 0.0), (0.0, 1.5 * H, 0.0), (0.03, 2.5 * H, 0.0)),
        frozenset(),
        False,
    ),
)
