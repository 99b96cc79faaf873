"""The human-data loader: the shipped data, both layouts, and one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from cogmodel.errors import DataFileError
from cogmodel.humandata import DEFAULT_DATA, load_human_data, wide
from cogmodel.scene import Block, Pose, Problem, ProblemSet, Scene


def _problem_set(ids: list[int]) -> ProblemSet:
    scene = Scene(0, (Block("R", "red", Pose(0.0, 0.05)),))
    return ProblemSet("test.toml", (scene,), tuple(Problem(i, scene, scene) for i in ids))


def test_shipped_data_matches_the_digitized_figure() -> None:
    data = load_human_data(DEFAULT_DATA, _problem_set(list(range(1, 35))))
    assert len(data) == 68
    assert set(data["experiment"]) == {"physical", "mental"}
    assert (data.loc[data["experiment"] == "physical", "n"] == 10).all()
    assert (data.loc[data["experiment"] == "mental", "n"] == 40).all()
    table = wide(data)
    original = pd.read_csv(DEFAULT_DATA.parent / "human_fig2_digitized.csv", index_col="problem")
    pd.testing.assert_frame_equal(table, original, check_names=False)
    assert table["physical"].corr(table["mental"]) == pytest.approx(0.731, abs=0.001)


def test_per_participant_file_is_aggregated(tmp_path: Path) -> None:
    path = tmp_path / "people.csv"
    path.write_text(
        "participant,problem,experiment,kind,response\n"
        "a,1,lab,binomial,1\nb,1,lab,binomial,0\nc,1,lab,binomial,1\n"
        "a,2,lab,binomial,0\nb,2,lab,binomial,0\n"
    )
    data = load_human_data(path, _problem_set([1, 2]))
    row = data.set_index("problem").loc[1]
    assert row["value"] == pytest.approx(2 / 3)
    assert row["n"] == 3
    assert len(data.attrs["participants"]) == 5


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("problem,experiment,kind,value\n1,lab,binomial,0.5\n", "missing column(s) n"),
        ("problem,experiment,kind,value,n,extra\n1,lab,binomial,0.5,10,x\n", "unknown column"),
        ("problem,experiment,kind,value,n\n1,lab,binomial,1.5,10\n", "row 2, column value"),
        ("problem,experiment,kind,value,n\n1,lab,binomial,-0.1,10\n", "outside [0, 1]"),
        ("problem,experiment,kind,value,n\n1,lab,poll,0.5,10\n", "column kind"),
        ("problem,experiment,kind,value,n\n1,lab,binomial,abc,10\n", "not a number"),
        ("problem,experiment,kind,value,n\n1,lab,binomial,0.5,0\n", "column n"),
        ("problem,experiment,kind,value,n\n1,lab,binomial,,10\n", "empty value"),
        (
            "problem,experiment,kind,value,n\n1,lab,binomial,0.5,10\n1,lab,binomial,0.4,10\n",
            "duplicate problem 1",
        ),
        ("problem,experiment,kind,value,n\n99,lab,binomial,0.5,10\n", "[99] are not in test.toml"),
        (
            "participant,problem,experiment,kind,response\na,1,lab,binomial,0.5\n",
            "binomial response is 0 or 1",
        ),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(DataFileError) as info:
        load_human_data(path, _problem_set([1, 2]))
    text = str(info.value)
    assert message in text
    assert str(path) in text
    assert "\n" not in text


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="file not found"):
        load_human_data(tmp_path / "nope.csv")
