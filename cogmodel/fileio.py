"""Atomic, deterministic output: every file cogmodel writes goes through here.

A file is written to a temporary file in its own folder and renamed into place, so a crash never
leaves a half-written output; it gets the permissions the umask allows (as ``open`` would), not
the temporary file's 0600. Figures are saved without the software/date metadata, so the same
figure gives the same bytes (reports are byte-for-byte reproducible). An output that cannot be
written (no permission, a folder in the way, a full disk) is an :class:`OutputError` naming it.

A command's output *folder* (a report) is replaced as a whole by :class:`OutputFolder`.
"""

from __future__ import annotations

import csv
import ctypes
import errno
import glob
import io
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from cogmodel.errors import CogmodelError, OutputError

if TYPE_CHECKING:  # matplotlib is slow to import; only figures need it
    from matplotlib.figure import Figure


def _read_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: The umask the process started with (read once: setting it to read it is not thread-safe).
_UMASK = _read_umask()
#: Mode of every file written: what ``open`` would give.
FILE_MODE = 0o666 & ~_UMASK


def cannot_write(path: Path, exc: OSError) -> OutputError:
    """The one-line error for an output that the system refused (EACCES, ENOSPC, EISDIR...)."""
    return OutputError(f"{path}: cannot write: {exc.strerror or exc}")


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise cannot_write(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            os.fchmod(f.fileno(), FILE_MODE)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise cannot_write(path, exc) from None
        raise
    return path


def write_rows(path: str | Path, columns: Sequence[str], rows: Iterable[dict[str, object]]) -> Path:
    """Write dict rows as a CSV with a header, atomically: never a half-written table."""
    buf = io.StringIO(newline="")
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return atomic_write(path, buf.getvalue())


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    """A figure as PNG bytes, without metadata that would change from run to run."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path, dpi: int = 100) -> Path:
    """Save a PNG (:func:`figure_png`) atomically."""
    return atomic_write(path, figure_png(fig, dpi))


def display_path(path: str | Path) -> str:
    """A path as reports show it: relative to the working directory when inside it.

    Keeps generated reports identical across clones in different folders.
    """
    path = Path(path).resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.as_posix()


def check_input_file(path: Path, error: type[CogmodelError] = CogmodelError) -> None:
    """Raise ``error`` naming ``path`` unless it is a regular file we may read.

    Checked before opening: a folder, a device or a FIFO would fail with a traceback or block.
    """
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{path}: not a regular file")
    if not os.access(path, os.R_OK):
        raise error(f"{path}: cannot read: permission denied")


def check_writable_folder(
    folder: Path, label: str, error: type[CogmodelError] = OutputError
) -> None:
    """Raise ``error`` unless files can be created in ``folder`` (or, if absent, where it would be
    created): found before any computing, not after it. Probed with a real file, because
    ``os.access`` does not know about read-only mounts and says yes to root."""
    existing = folder.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise error(f"{label} {folder}: {existing} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".cogmodel-probe-")
    except OSError as exc:
        raise error(f"{label} {folder}: cannot write in {existing}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)


#: The file in an output folder that says which command wrote which file.
MANIFEST = ".cogmodel-files.json"


class OutputFolder:
    """An output folder that commands share (``reports/``), each replacing its own files as a whole.

    The new files are written into a temporary sibling folder, the other commands' files are
    linked in beside them, and the sibling is swapped with the folder in one step, so a reader (or
    a crash, a kill, a full disk) sees the old folder or the new one, never a mix; files this
    command wrote last time and not this time are gone. :data:`MANIFEST` records the owner of
    every file; a folder holding files cogmodel did not write is refused, never emptied.
    """

    def __init__(self, path: str | Path, owner: str, label: str = "--out") -> None:
        self.path = Path(path)
        self.owner = owner
        self.label = label
        #: The files (relative paths) the last :meth:`replace` wrote.
        self.written: list[str] = []

    def fail(self, message: str) -> OutputError:
        return OutputError(f"{self.label} {self.path}: {message}")

    def owners(self) -> dict[str, str]:
        """The folder's files (relative POSIX paths) and the command that wrote each."""
        if not self.path.exists():
            return {}
        if not self.path.is_dir():
            raise self.fail("exists and is not a folder")
        found = sorted(
            p.relative_to(self.path).as_posix()
            for p in self.path.rglob("*")
            if not p.is_dir() and p.name != MANIFEST
        )
        manifest = self.path / MANIFEST
        if not manifest.exists():
            if found:
                raise self.fail(
                    f"not empty and not a cogmodel output folder (no {MANIFEST}; it holds "
                    f"{found[0]}); choose another folder or empty it"
                )
            return {}
        try:
            owners = json.loads(manifest.read_text())["files"]
            if not all(isinstance(v, str) for v in owners.values()):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            raise self.fail(
                f"{MANIFEST} is unreadable; remove the folder or choose another"
            ) from None
        foreign = [f for f in found if f not in owners]
        if foreign:
            raise self.fail(
                f"holds {foreign[0]}, which cogmodel did not write; move it away or choose "
                "another folder"
            )
        return {f: owners[f] for f in found}

    def check(self, names: Iterable[str] = ()) -> None:
        """Every check before any computing: the folder is ours or new, it and its parent are
        writable, and none of ``names`` (files this run will write) belongs to another command."""
        owners = self.owners()
        for name in names:
            if owners.get(name, self.owner) != self.owner:
                raise self.fail(
                    f"{name} there belongs to the output of `cogmodel {owners[name]}`; "
                    "choose another folder"
                )
        check_writable_folder(self.path.parent, self.label)
        if self.path.exists():
            check_writable_folder(self.path, self.label)

    @contextmanager
    def replace(self) -> Iterator[Path]:
        """A staging folder to write this command's files into; on a clean exit it becomes the
        folder, with the other commands' files kept. On any error the old folder stays as it was."""
        self._remove_stale_siblings()
        self.owners()  # refuse a foreign folder before writing anything
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=self._sibling("new")))
        except OSError as exc:
            raise cannot_write(self.path, exc) from None
        try:
            yield staging
            # read again: a file that appeared during the run (say, a cache) must not be lost
            kept = {f: o for f, o in self.owners().items() if o != self.owner}
            mine = sorted(
                p.relative_to(staging).as_posix() for p in staging.rglob("*") if p.is_file()
            )
            clash = sorted(set(mine) & set(kept))
            if clash:
                raise self.fail(f"{clash[0]} belongs to `cogmodel {kept[clash[0]]}`")
            for name in kept:
                _link_or_copy(self.path / name, staging / name)
            owners = {**kept, **dict.fromkeys(mine, self.owner)}
            manifest = {"format": 1, "files": dict(sorted(owners.items()))}
            atomic_write(staging / MANIFEST, json.dumps(manifest, indent=1) + "\n")
            os.chmod(staging, 0o777 & ~_UMASK)
            self._swap_in(staging)
            self.written = mine
        except BaseException as exc:
            shutil.rmtree(staging, ignore_errors=True)
            if isinstance(exc, OSError):
                raise cannot_write(self.path, exc) from None
            raise

    def _sibling(self, kind: str) -> str:
        return f".{self.path.name}.cogmodel-{kind}-{os.getpid()}-"

    def _swap_in(self, staging: Path) -> None:
        if not self.path.exists():
            os.rename(staging, self.path)
            return
        old = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=self._sibling("old")))
        if _exchange(staging, self.path):
            os.rename(staging, old / "folder")
        else:  # no atomic exchange on this system: two renames, a moment without the folder
            os.rename(self.path, old / "folder")
            os.rename(staging, self.path)
        shutil.rmtree(old, ignore_errors=True)

    def _remove_stale_siblings(self) -> None:
        """Staging folders of runs that were killed (their process is gone)."""
        parent = self.path.parent
        if not parent.is_dir():
            return
        for p in parent.glob(f".{glob.escape(self.path.name)}.cogmodel-*-*-*"):
            pid = p.name.rsplit("-", 2)[-2]
            if pid.isdigit() and not _alive(int(pid)):
                shutil.rmtree(p, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _link_or_copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:  # a file system without hard links
        shutil.copy2(src, dst)


_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))
