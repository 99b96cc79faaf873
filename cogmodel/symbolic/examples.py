"""Hand-made problems for tests, benchmarks and the docs: the paper's Figure 3 problem, a swap of
two blocks on the table, and generated tower problems with any number of blocks.

All blocks have the default 10 x 5 x 5 cm size; poses follow :mod:`cogmodel.scene.model`.
"""

from __future__ import annotations

import math

from cogmodel.scene import DEFAULT_SIZE, Block, Pose, Problem, Scene

_H, _W = DEFAULT_SIZE[0], DEFAULT_SIZE[1]
_COLOURS = {"R": "red", "Y": "yellow", "B": "blue"}


def _block(name: str, x: float, z: float, lying: bool = False) -> Block:
    return Block(name, _COLOURS.get(name, "grey"), Pose(x, z, math.pi / 2 if lying else 0.0))


def figure3_problem() -> Problem:
    """Figure 3A: B upright on the middle spot, Y lying on B, R upright on Y; in the target Y lies
    shifted to the left on B and R stands on Y above B."""
    initial = Scene(
        "fig3-initial",
        (_block("B", 0.0, _H / 2), _block("Y", 0.0, _H + _W / 2, True), _block("R", 0.0, 0.2)),
    )
    target = Scene(
        "fig3-target",
        (
            _block("B", 0.0, _H / 2),
            _block("Y", -0.025, _H + _W / 2, True),
            _block("R", 0.0, _H + _W + _H / 2),
        ),
    )
    return Problem(3000, initial, target)


def swap_problem() -> Problem:
    """Problem 1 of the paper: blue, red, yellow on the three spots; red and yellow swap."""
    xs = {"B": -0.125, "R": 0.0, "Y": 0.125}
    initial = Scene("swap-initial", tuple(_block(n, x, _H / 2) for n, x in xs.items()))
    xs["R"], xs["Y"] = xs["Y"], xs["R"]
    target = Scene("swap-target", tuple(_block(n, x, _H / 2) for n, x in xs.items()))
    return Problem(1000, initial, target)


def towers_scene(id: str, towers: dict[float, list[str]]) -> Scene:
    """Upright towers: ``{x: [bottom, ..., top]}``."""
    blocks = [
        _block(name, x, _H / 2 + level * _H)
        for x, names in towers.items()
        for level, name in enumerate(names)
    ]
    return Scene(id, tuple(blocks))


def tower_problem(n: int) -> Problem:
    """n blocks: two towers (left spot, middle spot) rebuilt as one reversed-order tower on the
    right spot -- too large for exhaustive enumeration from n = 5 on."""
    names = [f"b{i}" for i in range(n)]
    half = (n + 1) // 2
    initial = towers_scene(f"tower{n}-initial", {-0.125: names[:half], 0.0: names[half:]})
    target = towers_scene(f"tower{n}-target", {0.125: names[::-1]})
    return Problem(9000 + n, initial, target)
