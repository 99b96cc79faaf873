"""A content-addressed disk cache for expensive results (plans, motions, stability verdicts, fits).

An entry's key is the sha256 of a canonical serialisation of everything its value depends on:
a kind (what is computed), the inputs and settings, the cache format version and a fingerprint of
the source code that computes it. Change any of these and the key changes, so an old result is
never returned for new inputs or new code.

Each entry file carries its own header (format version, key, sha256 of the payload). On reading,
an entry whose header is missing or different, whose payload is truncated or whose checksum does
not match, or which cannot be unpickled, is counted as *bad*, recomputed and overwritten, never
trusted. Writes go to a temporary file in the same directory and are renamed into place, so a
crashed or concurrent writer never leaves a half-written entry behind.

Location: ``$COGMODEL_CACHE`` if set, else ``<repo>/.cache/cogmodel`` (gitignored).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import importlib
import math
import os
import pickle
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from cogmodel.errors import CacheError
from cogmodel.fileio import atomic_write, check_writable_folder

#: Bump when the entry file layout or the canonical serialisation changes.
FORMAT_VERSION = 1
_MAGIC = b"cogmodel-cache"
_REPO = Path(__file__).resolve().parents[1]

T = TypeVar("T")


def default_cache_dir() -> Path:
    env = os.environ.get("COGMODEL_CACHE")
    return Path(env) if env else _REPO / ".cache" / "cogmodel"


def canonical(obj: Any) -> str:
    """A deterministic text form of plain values, dataclasses and numpy arrays, for hashing.

    Dataclasses contribute their qualified class name and every field, dict keys are sorted and
    floats are written exactly (``float.hex``), so equal inputs always give the same text.
    """
    if obj is None or isinstance(obj, bool | int | str):
        return repr(obj)
    if isinstance(obj, float):
        return "nan" if math.isnan(obj) else obj.hex()
    if isinstance(obj, enum.Enum):
        return f"{type(obj).__qualname__}.{obj.name}"
    if isinstance(obj, np.ndarray):
        return f"array({obj.dtype.str},{obj.shape},{obj.tobytes().hex()})"
    if isinstance(obj, np.generic):
        return canonical(obj.item())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        parts = [f"{f.name}={canonical(getattr(obj, f.name))}" for f in dataclasses.fields(obj)]
        return f"{type(obj).__module__}.{type(obj).__qualname__}({','.join(parts)})"
    if isinstance(obj, dict):
        items = sorted((canonical(k), canonical(v)) for k, v in obj.items())
        return "{" + ",".join(f"{k}:{v}" for k, v in items) + "}"
    if isinstance(obj, frozenset | set):
        return "set(" + ",".join(sorted(canonical(x) for x in obj)) + ")"
    if isinstance(obj, tuple | list):
        return "(" + ",".join(canonical(x) for x in obj) + ")"
    raise TypeError(f"cannot build a cache key from a {type(obj).__name__}: {obj!r}")


@functools.cache
def code_fingerprint(*modules: str) -> str:
    """sha256 of the source files of the named modules or packages (recursively).

    Part of every key, so results computed by older code are never reused.
    """
    h = hashlib.sha256()
    for name in sorted(modules):
        mod = importlib.import_module(name)
        if hasattr(mod, "__path__"):  # a package, possibly a namespace package without __init__
            roots = [Path(p) for p in mod.__path__]
            files = [(r, f) for r in roots for f in sorted(r.rglob("*.py"))]
        else:
            path = Path(mod.__file__ or "")
            files = [(path.parent, path)]
        for root, f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def content_key(kind: str, inputs: Any, code: str = "") -> str:
    """The key of an entry: sha256 over kind, format version, code fingerprint and inputs."""
    text = f"{kind}\n{FORMAT_VERSION}\n{code}\n{canonical(inputs)}"
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class CacheStats:
    """What happened to the look-ups of one :class:`Cache` object (in this process)."""

    hits: int = 0
    misses: int = 0
    bad: int = 0  # corrupt, truncated or stale entries that were recomputed


@dataclass
class Cache:
    """Disk cache rooted at ``root``; ``enabled=False`` computes everything and stores nothing."""

    root: Path = field(default_factory=default_cache_dir)
    enabled: bool = True
    stats: CacheStats = field(default_factory=CacheStats, compare=False)

    def __post_init__(self) -> None:
        self.root = Path(self.root)

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.pkl"

    def check(self, label: str = "cache folder") -> None:
        """Raise :class:`CacheError` unless entries can be stored: before any computing, so an
        unwritable cache is not found only when the first result is ready."""
        if self.enabled:
            check_writable_folder(self.root, label, CacheError)

    def load(self, key: str) -> tuple[bool, Any]:
        """(True, value) for a sound entry; (False, None) when absent or not to be trusted.

        An entry that cannot be read at all (a folder in its place, no permission) is a
        :class:`CacheError`: recomputing could not store the result there either.
        """
        path = self.path(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return False, None
        except OSError as exc:
            raise CacheError(
                f"{path}: cache entry cannot be read ({exc.strerror}); remove it"
            ) from None
        header, sep, payload = data.partition(b"\n")
        fields = header.split(b" ")
        expected = [_MAGIC, str(FORMAT_VERSION).encode(), key.encode()]
        if (
            not sep
            or len(fields) != 4
            or fields[:3] != expected
            or hashlib.sha256(payload).hexdigest().encode() != fields[3]
        ):
            self.stats.bad += 1
            return False, None
        try:
            return True, pickle.loads(payload)
        except Exception:  # a sound file whose classes no longer load is stale: recompute it
            self.stats.bad += 1
            return False, None

    def store(self, key: str, value: Any) -> None:
        """Write atomically: a temporary file in the same directory, then a rename."""
        payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        header = b" ".join(
            [
                _MAGIC,
                str(FORMAT_VERSION).encode(),
                key.encode(),
                hashlib.sha256(payload).hexdigest().encode(),
            ]
        )
        atomic_write(self.path(key), header + b"\n" + payload)

    def get_or_compute(self, kind: str, inputs: Any, compute: Callable[[], T], code: str = "") -> T:
        """The cached value for (kind, inputs, code), computing and storing it when needed."""
        return self.get_or_compute_key(content_key(kind, inputs, code), compute)

    def get_or_compute_key(self, key: str, compute: Callable[[], T]) -> T:
        """As :meth:`get_or_compute`, for a caller that already holds the key."""
        found, value = self.lookup(key)
        if found:
            return value
        value = compute()
        if self.enabled:
            self.store(key, value)
        return value

    def lookup(self, key: str) -> tuple[bool, Any]:
        """:meth:`load`, counted as a hit or a miss; a disabled cache finds nothing. For a caller
        that computes the misses together (in parallel) and stores each one itself."""
        if not self.enabled:
            return False, None
        found, value = self.load(key)
        if found:
            self.stats.hits += 1
        else:
            self.stats.misses += 1
        return found, value
