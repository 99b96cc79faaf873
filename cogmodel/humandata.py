"""Loading human data: the proportion of one-hand solutions (or one-hand judgments) per problem.

Two layouts are read (format documented in data/README.md):

* aggregated, one row per problem and experiment: ``problem, experiment, kind, value, n``;
* per participant, one row per participant, problem and experiment:
  ``participant, problem, experiment, kind, response``.

``kind`` is ``binomial`` (value = share of ``n`` people who used one hand; a participant's response
is 0 or 1) or ``rating`` (value = mean of ``n`` judgments on a 0-1 scale, 1 = "only one hand").
Every check raises :class:`DataFileError` with one line naming the file, row and column.
Problem ids are integers from 1 to 2**63 - 1 (as in problem files) and ``n`` is at most
:data:`MAX_N`: beyond that a number is a typo, or would wrap round when stored as an integer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cogmodel.errors import DataFileError
from cogmodel.fileio import check_input_file
from cogmodel.scene import ProblemSet
from cogmodel.scene.loading import ID_MAX

#: The paper's data (digitized from its Figure 2), shipped with the repository.
DEFAULT_DATA = Path(__file__).resolve().parents[1] / "data" / "human.csv"

KINDS = ("binomial", "rating")
AGGREGATED = ("problem", "experiment", "kind", "value", "n")
PER_PARTICIPANT = ("participant", "problem", "experiment", "kind", "response")
#: The largest number of participants behind one value that is not a typo.
MAX_N = 1_000_000


def load_human_data(
    path: str | Path = DEFAULT_DATA, problems: ProblemSet | None = None
) -> pd.DataFrame:
    """Read a data file and return it aggregated: ``problem, experiment, kind, value, n``.

    With a per-participant file the frame also carries ``attrs["participants"]``, the raw rows
    (so the bootstrap can resample participants). If ``problems`` is given, every problem id in the
    data must exist in it.
    """
    path = Path(path)
    check_input_file(path, DataFileError)
    try:
        raw = pd.read_csv(path, skipinitialspace=True)
    except OSError as exc:
        raise DataFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: not a readable CSV file: {exc}".splitlines()[0]) from None
    columns = set(raw.columns)
    if "participant" in columns:
        rows = _check(raw, path, PER_PARTICIPANT, "response")
        data = _aggregate(rows)
        data.attrs["participants"] = rows
    else:
        data = _check(raw, path, AGGREGATED, "value")
        bad = (data["n"] != np.floor(data["n"])) | (data["n"] < 1) | (data["n"] > MAX_N)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise DataFileError(
                f"{path}: row {row + 2}, column n: expected an integer number of participants "
                f"from 1 to {MAX_N}"
            )
        data["n"] = data["n"].astype(int)
        dup = data.duplicated(["problem", "experiment"])
        if dup.any():
            row = int(np.flatnonzero(dup)[0])
            raise DataFileError(
                f"{path}: row {row + 2}: duplicate problem {data['problem'][row]} "
                f"in experiment {data['experiment'][row]!r}"
            )
    kinds = data.groupby("experiment")["kind"].nunique()
    if (kinds > 1).any():
        raise DataFileError(f"{path}: column kind: experiment {kinds.idxmax()!r} mixes kinds")
    if problems is not None:
        known = {p.id for p in problems.problems}
        unknown = sorted(set(data["problem"]) - known)
        if unknown:
            raise DataFileError(
                f"{path}: column problem: problem(s) {unknown} are not in {problems.source}"
            )
    return data


def _check(raw: pd.DataFrame, path: Path, required: tuple[str, ...], value: str) -> pd.DataFrame:
    missing = [c for c in required if c not in raw.columns]
    if missing:
        raise DataFileError(
            f"{path}: missing column(s) {', '.join(missing)} (expected {', '.join(required)})"
        )
    extra = [c for c in raw.columns if c not in required]
    if extra:
        raise DataFileError(f"{path}: unknown column(s) {', '.join(map(str, extra))}")
    if raw.empty:
        raise DataFileError(f"{path}: no data rows")
    df = raw.loc[:, list(required)].copy()
    for col in required:
        if df[col].isna().any():
            row = int(np.flatnonzero(df[col].isna())[0])
            raise DataFileError(f"{path}: row {row + 2}, column {col}: empty value")
    numeric = ["problem", value] + (["n"] if "n" in required else [])
    for col in numeric:
        converted = pd.to_numeric(df[col], errors="coerce")
        if converted.isna().any():
            row = int(np.flatnonzero(converted.isna())[0])
            raise DataFileError(
                f"{path}: row {row + 2}, column {col}: not a number: {df[col].iloc[row]!r}"
            )
        df[col] = converted
    ids = df["problem"]
    # integer columns compare exactly; in a float column 2**63 equals float(ID_MAX) and would wrap
    too_big = ids >= 2.0**63 if ids.dtype.kind == "f" else ids > ID_MAX
    bad_id = (ids != np.floor(ids)) | (ids < 1) | too_big
    if bad_id.any():
        row = int(np.flatnonzero(bad_id)[0])
        raise DataFileError(
            f"{path}: row {row + 2}, column problem: expected an integer id from 1 to "
            f"2**63 - 1, got {ids.iloc[row]}"
        )
    df["problem"] = df["problem"].astype(np.int64)
    outside = (df[value] < 0) | (df[value] > 1)
    if outside.any():
        row = int(np.flatnonzero(outside)[0])
        raise DataFileError(
            f"{path}: row {row + 2}, column {value}: {df[value].iloc[row]} is outside [0, 1]"
        )
    bad_kind = ~df["kind"].isin(KINDS)
    if bad_kind.any():
        row = int(np.flatnonzero(bad_kind)[0])
        raise DataFileError(
            f"{path}: row {row + 2}, column kind: {df['kind'].iloc[row]!r} is not "
            f"one of {', '.join(KINDS)}"
        )
    df["experiment"] = df["experiment"].astype(str)
    if "participant" in df.columns:
        df["participant"] = df["participant"].astype(str)
        binary = (df["kind"] == "binomial") & ~df["response"].isin([0, 1])
        if binary.any():
            row = int(np.flatnonzero(binary)[0])
            raise DataFileError(
                f"{path}: row {row + 2}, column response: a binomial response "
                f"is 0 or 1, got {df['response'].iloc[row]}"
            )
        dup = df.duplicated(["participant", "problem", "experiment"])
        if dup.any():
            row = int(np.flatnonzero(dup)[0])
            raise DataFileError(f"{path}: row {row + 2}: duplicate participant/problem/experiment")
    return df


def _aggregate(rows: pd.DataFrame) -> pd.DataFrame:
    """Per-participant rows to one row per problem and experiment (mean response, count)."""
    grouped = rows.groupby(["experiment", "problem"], sort=False)
    out = grouped.agg(
        kind=("kind", "first"), value=("response", "mean"), n=("response", "size")
    ).reset_index()
    return out.loc[:, list(AGGREGATED)]


def wide(data: pd.DataFrame) -> pd.DataFrame:
    """Problems as rows, experiments as columns of values (for tables and correlations)."""
    order = list(dict.fromkeys(data["experiment"]))
    table = data.pivot(index="problem", columns="experiment", values="value")
    return table.loc[:, order]
