"""The content-hash cache: keys follow content, bad entries are recomputed, writes are atomic."""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

import numpy as np
import pytest

from cogmodel.cache import FORMAT_VERSION, Cache, canonical, code_fingerprint, content_key
from cogmodel.scene import Block, Pose, Scene


def scene(x: float) -> Scene:
    return Scene(1, (Block("R", "red", Pose(x, 0.05)),))


class Counter:
    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> dict:
        self.calls += 1
        return {"value": np.arange(3.0), "calls": self.calls}


def test_key_follows_content_not_identity() -> None:
    assert content_key("k", scene(0.0)) == content_key("k", scene(0.0))
    assert content_key("k", scene(0.0)) != content_key("k", scene(1e-12))
    assert content_key("k", scene(0.0)) != content_key("other", scene(0.0))
    assert content_key("k", scene(0.0), code="a") != content_key("k", scene(0.0), code="b")
    assert canonical({"b": 1, "a": 2.5}) == canonical({"a": 2.5, "b": 1})
    assert canonical((1, 2)) != canonical((2, 1))
    assert canonical(np.zeros(2)) != canonical(np.zeros(2, dtype=np.float32))
    with pytest.raises(TypeError):
        canonical(object())


def test_code_fingerprint_changes_with_source(tmp_path: Path, monkeypatch) -> None:
    mod = tmp_path / "fp_probe_mod.py"
    mod.write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    first = code_fingerprint("fp_probe_mod")
    assert first == code_fingerprint("fp_probe_mod")
    code_fingerprint.cache_clear()
    mod.write_text("X = 2\n")
    assert code_fingerprint("fp_probe_mod") != first


def test_hit_after_miss(tmp_path: Path) -> None:
    cache, compute = Cache(tmp_path), Counter()
    a = cache.get_or_compute("k", scene(0.0), compute)
    b = cache.get_or_compute("k", scene(0.0), compute)
    assert compute.calls == 1 and b["calls"] == 1 and np.array_equal(a["value"], b["value"])
    assert (cache.stats.hits, cache.stats.misses, cache.stats.bad) == (1, 1, 0)
    # a fresh Cache object (another process) reads the same entry
    assert Cache(tmp_path).get_or_compute("k", scene(0.0), compute)["calls"] == 1
    assert not list(tmp_path.rglob("*.tmp"))


def _entry(cache: Cache) -> Path:
    (path,) = list(cache.root.rglob("*.pkl"))
    return path


@pytest.mark.parametrize(
    "damage",
    [
        "truncate",
        "flip-payload-byte",
        "empty",
        "old-format",
        "other-key",
        "unloadable-payload",
    ],
)
def test_bad_entries_are_recomputed_and_overwritten(tmp_path: Path, damage: str) -> None:
    cache, compute = Cache(tmp_path), Counter()
    cache.get_or_compute("k", scene(0.0), compute)
    path = _entry(cache)
    data = path.read_bytes()
    header, _, payload = data.partition(b"\n")
    if damage == "truncate":
        path.write_bytes(data[: len(data) - 7])
    elif damage == "flip-payload-byte":
        i = len(header) + 1 + len(payload) // 2
        path.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "old-format":
        path.write_bytes(header.replace(f" {FORMAT_VERSION} ".encode(), b" 0 ") + b"\n" + payload)
    elif damage == "other-key":
        # a sound entry copied under the wrong name must not be trusted either
        other = content_key("k", scene(1.0))
        path.write_bytes(header.replace(path.stem.encode(), other.encode()) + b"\n" + payload)
    elif damage == "unloadable-payload":
        junk = pickle.dumps(1)[:-1]  # checksum matches, but it is not a whole pickle
        fields = header.split(b" ")
        fields[3] = hashlib.sha256(junk).hexdigest().encode()
        path.write_bytes(b" ".join(fields) + b"\n" + junk)
    value = cache.get_or_compute("k", scene(0.0), compute)
    assert compute.calls == 2 and value["calls"] == 2
    assert cache.stats.bad == 1
    # the entry was overwritten with a sound one
    assert Cache(tmp_path).get_or_compute("k", scene(0.0), compute)["calls"] == 2


def test_disabled_cache_stores_nothing(tmp_path: Path) -> None:
    cache, compute = Cache(tmp_path, enabled=False), Counter()
    cache.get_or_compute("k", 1, compute)
    cache.get_or_compute("k", 1, compute)
    assert compute.calls == 2 and not list(tmp_path.iterdir())


def test_default_location_honours_env(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("COGMODEL_CACHE", str(tmp_path / "c"))
    assert Cache().root == tmp_path / "c"
    monkeypatch.delenv("COGMODEL_CACHE")
    assert Cache().root.parts[-2:] == (".cache", "cogmodel")
