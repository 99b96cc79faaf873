"""Work spread over processes: every item's result once, computed elsewhere, errors raised."""

from __future__ import annotations

import os

import pytest

from cogmodel.processes import in_processes


def _scaled(shared: dict, item: int) -> tuple[int, int]:
    if item < 0:
        raise ValueError(f"negative item {item}")
    return shared["factor"] * item, os.getpid()


def test_every_item_once_with_its_result_in_other_processes():
    items = list(range(12))
    serial = dict(in_processes(_scaled, {"factor": 3}, items, n_jobs=1))
    assert {k: v[0] for k, v in serial.items()} == {i: 3 * i for i in items}
    assert {pid for _, pid in serial.values()} == {os.getpid()}  # one process: this one
    spread = list(in_processes(_scaled, {"factor": 3}, items, n_jobs=2))
    assert sorted(k for k, _ in spread) == items
    assert {k: v[0] for k, v in spread} == {i: 3 * i for i in items}
    assert os.getpid() not in {pid for _, (_, pid) in spread}


def test_an_error_in_a_process_is_raised_here():
    with pytest.raises(ValueError, match="negative item -1"):
        list(in_processes(_scaled, {"factor": 1}, [1, -1, 2], n_jobs=2))
