"""Reading and validating problem files (TOML; the format is documented in problems/README.md).

Every check raises :class:`ProblemFileError` with one line ``FILE: FIELD: what is wrong``.
Numbers must lie within sanity bounds (below): a value outside them is a typo (millimetres for
metres, grams for kilograms) or beyond what the physics engines simulate faithfully, and would
otherwise fail deep inside an engine or give silently wrong numbers.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from cogmodel.errors import ProblemFileError
from cogmodel.fileio import check_input_file
from cogmodel.scene.model import (
    DEFAULT_MASS,
    DEFAULT_SIZE,
    Block,
    ConfigId,
    Pose,
    Problem,
    ProblemSet,
    Scene,
    Table,
    Tolerances,
)
from cogmodel.scene.relations import lowest_point, reduced_angle, relations

FORMAT_VERSION = 1
#: Sanity bounds (inclusive), documented in problems/README.md.
SIZE_RANGE = (0.005, 1.0)  # m, each of height, width and depth
MASS_RANGE = (0.001, 10.0)  # kg
FRICTION_RANGE = (0.01, 2.0)
TABLE_RANGE = (-2.0, 2.0)  # m: x_min, x_max and the spots
POSE_LIMIT = 10.0  # m: |x| and |z| of a block centre
ANGLE_LIMIT_DEG = 360.0  # |angle| (angles are taken modulo 180 degrees anyway)
TOLERANCE_RANGES = {
    "contact": (1e-5, 0.05),
    "penetration": (1e-5, 0.05),
    "angle_deg": (0.01, 45.0),
    "position": (1e-5, 0.1),
}
#: Integer ids must fit a 64-bit signed integer (the tables and the data frames store them so).
ID_MAX = 2**63 - 1
#: The problem set of the paper, shipped with the repository.
DEFAULT_PROBLEMS = Path(__file__).resolve().parents[2] / "problems" / "paper.toml"

_TOP = {
    "format",
    "name",
    "description",
    "table",
    "tolerances",
    "blocks",
    "configurations",
    "problems",
}
_TABLE = {"spots", "x_min", "x_max", "friction"}
_TOLERANCES = {"contact", "penetration", "angle_deg", "position"}
_BLOCK = {"colour", "size", "mass"}
_CONFIG = {"id", "source", "note", "poses"}
_POSE = {"x", "z", "angle", "angle_deg"}
_PROBLEM = {"id", "initial", "target", "note"}


class _Reader:
    """Field access that knows the file and the dotted path of what it reads."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, field: str, message: str) -> ProblemFileError:
        return ProblemFileError(f"{self.path}: {field}: {message}")

    def table(self, value: Any, field: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field, f"expected a table, got {type(value).__name__}")
        for key in value:
            if key not in allowed:
                raise self.fail(
                    f"{field}.{key}" if field else key,
                    f"unknown field (allowed: {', '.join(sorted(allowed))})",
                )
        for key in sorted(required):
            if key not in value:
                raise self.fail(f"{field}.{key}" if field else key, "missing field")
        return value

    def number(self, value: Any, field: str, within: tuple[float, float] | None = None) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise self.fail(field, f"expected a finite number, got {value!r}")
        if within is not None and not within[0] <= value <= within[1]:
            raise self.fail(
                field, f"must be between {within[0]:g} and {within[1]:g}, got {value!r}"
            )
        return float(value)

    def ident(self, value: Any, field: str) -> ConfigId:
        if isinstance(value, bool) or not isinstance(value, int | str) or value == "":
            raise self.fail(field, f"expected an integer or a non-empty string, got {value!r}")
        if isinstance(value, int) and not 0 <= value <= ID_MAX:
            raise self.fail(field, f"an integer id must be between 0 and 2**63 - 1, got {value}")
        return value


def load_problems(path: str | Path = DEFAULT_PROBLEMS) -> ProblemSet:
    """Load and validate a problem file."""
    path = Path(path)
    check_input_file(path, ProblemFileError)
    try:
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
    except OSError as exc:
        raise ProblemFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ProblemFileError(f"{path}: not valid TOML: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: not valid TOML: {exc}") from None
    return parse_problems(raw, str(path))


def parse_problems(raw: dict, source: str) -> ProblemSet:
    """Validate the parsed contents of a problem file (``source`` names it in errors)."""
    r = _Reader(source)
    r.table(raw, "", _TOP, {"format", "blocks", "configurations"})
    if raw["format"] != FORMAT_VERSION:
        raise r.fail("format", f"unsupported format {raw['format']!r} (this version reads 1)")

    table = _parse_table(r, raw.get("table", {}))
    tolerances = _parse_tolerances(r, raw.get("tolerances", {}))
    blocks = _parse_blocks(r, raw["blocks"])

    if not isinstance(raw["configurations"], list) or not raw["configurations"]:
        raise r.fail("configurations", "expected a non-empty array of tables [[configurations]]")
    configs: dict[ConfigId, Scene] = {}
    for i, entry in enumerate(raw["configurations"]):
        scene = _parse_configuration(r, entry, f"configurations[{i}]", blocks, table, tolerances)
        if scene.id in configs:
            raise r.fail(f"configurations[{i}].id", f"duplicate configuration id {scene.id!r}")
        configs[scene.id] = scene

    problems: dict[int, Problem] = {}
    entries = raw.get("problems", [])
    if not isinstance(entries, list):
        raise r.fail("problems", "expected an array of tables [[problems]]")
    for i, entry in enumerate(entries):
        problem = _parse_problem(r, entry, f"problems[{i}]", configs)
        if problem.id in problems:
            raise r.fail(f"problems[{i}].id", f"duplicate problem id {problem.id}")
        problems[problem.id] = problem
    return ProblemSet(source, tuple(configs.values()), tuple(problems.values()))


def _parse_table(r: _Reader, raw: Any) -> Table:
    t = r.table(raw, "table", _TABLE, set())
    default = Table()
    spots = t.get("spots", list(default.spots))
    if not isinstance(spots, list) or not spots:
        raise r.fail("table.spots", "expected a non-empty list of x positions (m)")
    spots = tuple(r.number(s, f"table.spots[{i}]", TABLE_RANGE) for i, s in enumerate(spots))
    x_min = r.number(t.get("x_min", default.x_min), "table.x_min", TABLE_RANGE)
    x_max = r.number(t.get("x_max", default.x_max), "table.x_max", TABLE_RANGE)
    if x_min >= x_max:
        raise r.fail("table.x_max", f"must exceed x_min ({x_min})")
    for i, s in enumerate(spots):
        if not x_min <= s <= x_max:
            raise r.fail(f"table.spots[{i}]", f"spot {s} lies off the table [{x_min}, {x_max}]")
    friction = r.number(t.get("friction", default.friction), "table.friction", FRICTION_RANGE)
    return Table(spots, x_min, x_max, friction)


def _parse_tolerances(r: _Reader, raw: Any) -> Tolerances:
    t = r.table(raw, "tolerances", _TOLERANCES, set())
    d = Tolerances()
    defaults = {
        "contact": d.contact,
        "penetration": d.penetration,
        "angle_deg": math.degrees(d.angle),
        "position": d.position,
    }
    v = {
        key: r.number(t.get(key, default), f"tolerances.{key}", TOLERANCE_RANGES[key])
        for key, default in defaults.items()
    }
    return Tolerances(v["contact"], v["penetration"], math.radians(v["angle_deg"]), v["position"])


def _parse_blocks(r: _Reader, raw: Any) -> dict[str, Block]:
    if not isinstance(raw, dict) or not raw:
        raise r.fail("blocks", "expected a table of blocks, e.g. [blocks.R]")
    blocks: dict[str, Block] = {}
    for name, spec in raw.items():
        field = f"blocks.{name}"
        if name == "table" or not name.isidentifier():
            raise r.fail(field, "block names must be identifiers other than 'table'")
        b = r.table(spec, field, _BLOCK, {"colour"})
        if not isinstance(b["colour"], str) or not b["colour"]:
            raise r.fail(f"{field}.colour", "expected a colour name")
        size = b.get("size", list(DEFAULT_SIZE))
        if not isinstance(size, list) or len(size) != 3:
            raise r.fail(f"{field}.size", "expected [height, width, depth] in metres")
        size = tuple(r.number(v, f"{field}.size[{i}]", SIZE_RANGE) for i, v in enumerate(size))
        mass = r.number(b.get("mass", DEFAULT_MASS), f"{field}.mass", MASS_RANGE)
        blocks[name] = Block(name, b["colour"], Pose(0.0, 0.0, 0.0), size, mass)  # pose per scene
    return blocks


def _parse_pose(r: _Reader, raw: Any, field: str) -> Pose:
    p = r.table(raw, field, _POSE, {"x", "z"})
    if "angle" in p and "angle_deg" in p:
        raise r.fail(field, "give angle (rad) or angle_deg, not both")
    limit = (-ANGLE_LIMIT_DEG, ANGLE_LIMIT_DEG)
    angle = (
        math.radians(r.number(p["angle_deg"], f"{field}.angle_deg", limit))
        if "angle_deg" in p
        else r.number(p.get("angle", 0.0), f"{field}.angle", tuple(map(math.radians, limit)))
    )
    x, z = (r.number(p[k], f"{field}.{k}", (-POSE_LIMIT, POSE_LIMIT)) for k in ("x", "z"))
    return Pose(x, z, angle)


def _parse_configuration(
    r: _Reader, raw: Any, field: str, blocks: dict[str, Block], table: Table, tolerances: Tolerances
) -> Scene:
    c = r.table(raw, field, _CONFIG, {"id", "poses"})
    cid = r.ident(c["id"], f"{field}.id")
    poses = c["poses"]
    if not isinstance(poses, dict) or not poses:
        raise r.fail(
            f"{field}.poses", "expected a table of block poses, e.g. poses.R = {x=0, z=0.05}"
        )
    placed = []
    for name, pose in poses.items():
        if name not in blocks:
            raise r.fail(f"{field}.poses.{name}", f"unknown block (declared: {', '.join(blocks)})")
        placed.append(blocks[name].moved(_parse_pose(r, pose, f"{field}.poses.{name}")))
    scene = Scene(cid, tuple(placed), table, tolerances)
    check_scene(scene, lambda name, what: r.fail(f"{field}.poses.{name}", what))
    return scene


def check_scene(scene: Scene, fail) -> None:
    """Raise ``fail(block, message)`` if a scene is physically impossible as written.

    Checked: a block below the table, off the table's usable stretch, overlapping another block
    beyond the penetration tolerance, or resting on nothing (floating).
    """
    tol, table = scene.tolerances, scene.table
    rel = relations(scene)
    for b in scene.blocks:
        low = lowest_point(b)
        if low < -tol.penetration:
            raise fail(b.name, f"block reaches {-low * 1000:.1f} mm below the table surface")
        xs = b.corners()[:, 0]
        if xs.min() < table.x_min - tol.contact or xs.max() > table.x_max + tol.contact:
            raise fail(b.name, f"block leaves the table [{table.x_min}, {table.x_max}] m")
    depth, pair = rel.max_penetration()
    if pair is not None and depth > tol.penetration:
        raise fail(
            pair[0],
            f"overlaps block {pair[1]} by {depth * 1000:.1f} mm "
            f"(tolerance {tol.penetration * 1000:.1f} mm)",
        )
    for b in scene.blocks:
        if not rel.rests_on(b.name):
            raise fail(
                b.name,
                f"block floats: it rests on neither the table nor a block "
                f"(lowest point {lowest_point(b) * 1000:.1f} mm above the table)",
            )


def _parse_problem(r: _Reader, raw: Any, field: str, configs: dict[ConfigId, Scene]) -> Problem:
    p = r.table(raw, field, _PROBLEM, {"id", "initial", "target"})
    pid = p["id"]
    if isinstance(pid, bool) or not isinstance(pid, int):
        raise r.fail(f"{field}.id", f"expected an integer problem id, got {pid!r}")
    if not 1 <= pid <= ID_MAX:
        raise r.fail(f"{field}.id", f"a problem id must be between 1 and 2**63 - 1, got {pid}")
    scenes = []
    for key in ("initial", "target"):
        cid = r.ident(p[key], f"{field}.{key}")
        if cid not in configs:
            raise r.fail(f"{field}.{key}", f"unknown configuration {cid!r}")
        scenes.append(configs[cid])
    initial, target = scenes
    if sorted(initial.names) != sorted(target.names):
        raise r.fail(
            field,
            f"initial {initial.id!r} holds blocks {sorted(initial.names)} but "
            f"target {target.id!r} holds {sorted(target.names)}",
        )
    if already_solved(initial, target):
        raise r.fail(
            field,
            f"initial {initial.id!r} and target {target.id!r} are the same arrangement (every "
            "block already in place): there is nothing to re-arrange",
        )
    return Problem(pid, initial, target)


def already_solved(initial: Scene, target: Scene) -> bool:
    """Every block rests on what it rests on in the target, within the position and angle
    tolerances of its target pose: an empty problem, whose every plan would be the empty one."""
    tol = initial.tolerances
    rel_i, rel_t = relations(initial), relations(target)
    goal = {b.name: b for b in target.blocks}
    for b in initial.blocks:
        g = goal[b.name]
        if (
            set(rel_i.rests_on(b.name)) != set(rel_t.rests_on(b.name))
            or math.hypot(b.pose.x - g.pose.x, b.pose.z - g.pose.z) > tol.position
            or abs(reduced_angle(b.pose.angle - g.pose.angle)) > tol.angle
        ):
            return False
    return True
