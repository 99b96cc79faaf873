"""Problem-file validation: every error is one line naming the file and the field."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from cogmodel.cli import main
from cogmodel.errors import ProblemFileError
from cogmodel.scene import load_problems

GOOD = """
format = 1
[blocks.A]
colour = "red"
[blocks.C]
colour = "blue"
[[configurations]]
id = "start"
poses.A = { x = 0.0, z = 0.05 }
poses.C = { x = 0.0, z = 0.15 }
[[configurations]]
id = "end"
poses.A = { x = 0.125, z = 0.05 }
poses.C = { x = -0.125, z = 0.05, angle_deg = 0 }
[[problems]]
id = 1
initial = "start"
target = "end"
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "set.toml"
    path.write_text(textwrap.dedent(text))
    return path


def error(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(ProblemFileError) as info:
        load_problems(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    return message


def test_good_file_loads(tmp_path):
    ps = load_problems(write(tmp_path, GOOD))
    assert [c.id for c in ps.configurations] == ["start", "end"]
    assert ps.problem(1).target.block("C").pose.x == -0.125


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (lambda t: t.replace("format = 1", "format = 1\nformat = 2"), "", "not valid TOML"),
        (
            lambda t: t.replace('colour = "red"', 'colour = "red"\nshade = 3'),
            "blocks.A.shade",
            "unknown field",
        ),
        (lambda t: t.replace('id = "start"\n', ""), "configurations[0].id", "missing field"),
        (
            lambda t: t.replace("x = 0.0, z = 0.05", 'x = "left", z = 0.05'),
            "configurations[0].poses.A.x",
            "finite number",
        ),
        (lambda t: t.replace("z = 0.15", "z = 0.12"), "configurations[0].poses.", "overlaps block"),
        (lambda t: t.replace("z = 0.15", "z = 0.20"), "configurations[0].poses.C", "floats"),
        (
            lambda t: t.replace("x = 0.125, z = 0.05", "x = 0.125, z = 0.04"),
            "configurations[1].poses.A",
            "below the table",
        ),
        (
            lambda t: t.replace('target = "end"', 'target = "middle"'),
            "problems[0].target",
            "unknown configuration",
        ),
        (lambda t: t.replace('id = "end"', 'id = "start"'), "configurations[1].id", "duplicate"),
        (
            lambda t: t + '[[problems]]\nid = 1\ninitial = "end"\ntarget = "start"\n',
            "problems[1].id",
            "duplicate",
        ),
        (
            lambda t: t.replace("poses.C = { x = -0.125, z = 0.05, angle_deg = 0 }\n", ""),
            "problems[0]",
            "holds blocks",
        ),
        (
            lambda t: t.replace(
                "poses.C = { x = 0.0, z = 0.15 }", "poses.D = { x = 0.0, z = 0.15 }"
            ),
            "configurations[0].poses.D",
            "unknown block",
        ),
    ],
)
def test_each_error_names_file_and_field(tmp_path, edit, field, words):
    message = error(tmp_path, edit(GOOD))
    assert field in message and words in message, message


def test_missing_file_is_a_one_line_error(tmp_path):
    with pytest.raises(ProblemFileError, match="file not found"):
        load_problems(tmp_path / "nope.toml")


def test_problems_json_has_the_documented_shape(capsys):
    assert main(["problems", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"configurations", "problems"}
    assert len(data["configurations"]) == 35 and len(data["problems"]) == 34
    config = data["configurations"][4]
    assert set(config) == {"id", "blocks"} and config["id"] == 4
    block = {b["name"]: b for b in config["blocks"]}["B"]
    assert set(block) == {"name", "colour", "size", "mass", "pose", "orientation", "rests_on"}
    assert block["size"] == [0.10, 0.05, 0.05] and block["mass"] == 0.05
    assert set(block["pose"]) == {"x", "z", "angle"}
    assert block["orientation"] == "tilted" and block["rests_on"] == ["table", "Y"]
    assert data["problems"][0] == {"id": 1, "initial": 0, "target": 1}


def test_problems_command_exits_2_with_one_line_on_a_bad_file(tmp_path, capsys):
    path = write(tmp_path, GOOD.replace("z = 0.15", "z = 0.20"))
    assert main(["problems", "--problems", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and "floats" in err


def test_gallery_writes_one_png_per_problem(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    assert main(["gallery", "--problems", str(path), "--out", str(tmp_path / "rep")]) == 0
    md = (tmp_path / "rep" / "problems.md").read_text()
    assert "problems/problem_01.png" in md
    png = tmp_path / "rep" / "problems" / "problem_01.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list((tmp_path / "rep").rglob(".*.tmp"))  # no temporary files left
    assert not list(tmp_path.glob(".rep.*"))  # nor its staging folder
