"""Work spread over processes: every item's result once, computed elsewhere, errors raised."""

from __future__ import annotations

import os

import pytest

from cogmodel.cache import Cache
from cogmodel.processes import cached_or_computed, in_processes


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


def _tripled(shared: list, item: int) -> int:
    shared.append(item)  # what this process computed, in order (one process: the caller's list)
    return 3 * item


def _refused(shared: None, item: int) -> int:
    raise AssertionError(f"item {item} should have come from the cache")


def test_only_what_the_cache_lacks_is_computed_largest_first_and_then_stored(tmp_path):
    cache = Cache(tmp_path)
    work = {name: i for i, name in enumerate("abcde")}
    keys = {name: f"{ord(name):064x}" for name in "abcd"}  # "e" has no cache entry
    cache.store(keys["b"], 30)  # a stored value wins over what fn would compute
    computed: list[int] = []
    out = cached_or_computed(
        _tripled, computed, work, cache=cache, cache_keys=keys, size=lambda k: work[k]
    )
    assert out == {"a": 0, "b": 30, "c": 6, "d": 9, "e": 12}
    assert list(out) == list(work)  # in the order of the work
    assert computed == [4, 3, 2, 0]  # the misses only, the largest first
    assert (cache.stats.hits, cache.stats.misses) == (1, 3)
    again = cached_or_computed(
        _refused, None, {k: work[k] for k in "abcd"}, cache=cache, cache_keys=keys, n_jobs=2
    )
    assert again == {"a": 0, "b": 30, "c": 6, "d": 9}
    assert not cache.path(f"{ord('e'):064x}").exists()


def test_pieces_computed_in_other_processes_are_stored_here(tmp_path):
    cache = Cache(tmp_path)
    work = {i: i for i in range(6)}
    keys = {i: f"{i:064x}" for i in work}
    out = cached_or_computed(_scaled, {"factor": 2}, work, cache=cache, cache_keys=keys, n_jobs=2)
    assert {k: v[0] for k, v in out.items()} == {i: 2 * i for i in work}
    assert os.getpid() not in {pid for _, pid in out.values()}
    assert all(cache.load(keys[i]) == (True, out[i]) for i in work)
