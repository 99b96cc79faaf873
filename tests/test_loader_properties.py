"""Property tests of the problem and data loaders on generated files: every file either loads
or is refused with one line naming it (a :class:`CogmodelError`), never another exception."""

from __future__ import annotations

import copy
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pandas as pd
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cogmodel.errors import DataFileError, ProblemFileError
from cogmodel.humandata import load_human_data
from cogmodel.scene import ProblemSet, load_problems, parse_problems

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
VALID = tomllib.loads(
    """
format = 1
[table]
friction = 0.5
spots = [-0.125, 0.0, 0.125]
[tolerances]
contact = 0.003
[blocks.A]
colour = "red"
size = [0.10, 0.05, 0.05]
mass = 0.05
[blocks.C]
colour = "blue"
[[configurations]]
id = "start"
poses.A = { x = 0.0, z = 0.05 }
poses.C = { x = 0.0, z = 0.15 }
[[configurations]]
id = 2
poses.A = { x = 0.125, z = 0.05 }
poses.C = { x = -0.125, z = 0.05, angle_deg = 0 }
[[problems]]
id = 1
initial = "start"
target = 2
"""
)

numbers = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-0.5, max_value=0.5),  # geometry near the valid scale
    st.sampled_from([0, 1, -1, 0.05, 0.1, 1e-300, 1e300, 2**63, 2**63 - 1]),
)
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=8), st.sampled_from(["", "start"]))
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value inside the parsed file (dict keys and list indices)."""
    out = [prefix] if prefix else []
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else []
    )
    for key, child in items:
        out += _paths(child, (*prefix, key))
    return out


@st.composite
def mutated_files(draw: st.DrawFn) -> dict:
    """The valid file with a few values replaced, removed or added at random places."""
    raw = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(_paths(raw)))
        parent = raw
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "number", "delete", "add"]))
        if action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(values)
        else:
            parent[path[-1]] = draw(numbers if action == "number" else values)
        if not _paths(raw):
            break
    return raw


def _assert_one_line(exc: Exception, source: str) -> None:
    message = str(exc)
    assert len(message.splitlines()) == 1 and message.startswith(source), message


@SETTINGS
@given(mutated_files())
def test_a_problem_file_loads_or_is_one_line(raw: dict) -> None:
    try:
        result = parse_problems(raw, "gen.toml")
    except ProblemFileError as exc:
        _assert_one_line(exc, "gen.toml: ")
    else:
        assert isinstance(result, ProblemSet)
        for p in result.problems:
            assert 1 <= p.id < 2**63
        for c in result.configurations:
            for b in c.blocks:
                assert all(math.isfinite(v) for v in (*b.size, b.mass, b.pose.x, b.pose.z))


@SETTINGS
@given(st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode)))
def test_any_bytes_as_a_problem_file_load_or_are_one_line(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gen.toml"
        path.write_bytes(data)
        try:
            load_problems(path)
        except ProblemFileError as exc:
            _assert_one_line(exc, str(path))


HEADERS = [
    "problem,experiment,kind,value,n",
    "participant,problem,experiment,kind,response",
]
cells = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "binomial", "rating", "lab", "0", "1", "0.5", "3", "nan", '"', " "]),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=6),
)


@st.composite
def data_files(draw: st.DrawFn) -> str:
    header = draw(st.one_of(st.sampled_from(HEADERS), st.text(max_size=30)))
    width = header.count(",") + 1
    rows = draw(
        st.lists(
            st.lists(cells, min_size=width - 1, max_size=width + 1).map(",".join),
            max_size=6,
        )
    )
    return "\n".join([header, *rows]) + "\n"


@SETTINGS
@given(data_files())
def test_a_data_file_loads_or_is_one_line(text: str) -> None:
    problems = parse_problems(VALID, "valid.toml")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gen.csv"
        path.write_text(text)
        try:
            data = load_human_data(path, problems)
        except DataFileError as exc:
            _assert_one_line(exc, str(path))
        else:
            assert isinstance(data, pd.DataFrame)
            assert set(data["problem"]) <= {1}
            assert data["value"].between(0, 1).all() and (data["n"] >= 1).all()
