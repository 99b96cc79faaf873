"""Human data per experiment as arrays in problem order, checked against the predictions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from cogmodel.errors import DataFileError


@dataclass(frozen=True, eq=False)
class Observations:
    """One experiment's data: ``value`` of ``n`` people per problem.

    ``responses`` (participants x problems, NaN where a participant did not see a problem) is
    present when the data file had one row per participant, so the bootstrap can resample people.
    """

    experiment: str
    kind: str
    problems: tuple[int, ...]
    value: np.ndarray
    n: np.ndarray
    responses: np.ndarray | None = None

    @property
    def n_problems(self) -> int:
        return len(self.problems)


def experiments(data: pd.DataFrame) -> dict[str, Observations]:
    """Split a :func:`cogmodel.humandata.load_human_data` frame into experiments, in file order.

    Problems are sorted by id within each experiment.
    """
    raw = data.attrs.get("participants")
    out: dict[str, Observations] = {}
    for name in dict.fromkeys(data["experiment"]):
        rows = data[data["experiment"] == name].sort_values("problem")
        problems = tuple(int(p) for p in rows["problem"])
        responses = None
        if raw is not None:
            mine = raw[raw["experiment"] == name]
            table = mine.pivot(index="participant", columns="problem", values="response")
            responses = table.reindex(columns=list(problems)).to_numpy(dtype=float)
        out[str(name)] = Observations(
            experiment=str(name),
            kind=str(rows["kind"].iloc[0]),
            problems=problems,
            value=rows["value"].to_numpy(dtype=float),
            n=rows["n"].to_numpy(dtype=float),
            responses=responses,
        )
    return out


def columns_for(
    predicted: Sequence[int], observed: Sequence[int], what: str = "the predictions"
) -> np.ndarray:
    """Indices into ``predicted`` of each observed problem; a missing one is a data error."""
    index = {p: j for j, p in enumerate(predicted)}
    missing = [p for p in observed if p not in index]
    if missing:
        raise DataFileError(f"data: column problem: problem(s) {missing} are not in {what}")
    return np.array([index[p] for p in observed], dtype=int)
