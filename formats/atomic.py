"""Write files so that a failure never leaves a half-written file or a half-filled output folder.

:func:`atomic_write` writes to a temporary file beside the target and renames it into place (``os.replace``,
atomic on POSIX and Windows within one file system). :class:`OutputDir` is a small transaction over an output
folder: it creates the folder, hands out target paths (refusing to overwrite existing files unless asked), and on
failure removes exactly the files and folders this run created, nothing the user had before.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from .errors import WriteError

__all__ = ["OutputDir", "atomic_path", "atomic_write", "make_dirs", "remove_created"]


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", overwrite: bool = True,
                 encoding: str | None = "utf-8") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on a clean exit rename it to ``path``, on an exception delete it.

    Args:
        path: final file path; its folder must exist.
        mode: ``"wb"`` or ``"w"`` (text, ``encoding``, ``\\n`` line ends as written).
        overwrite: when False an existing ``path`` raises WriteError before anything is written.
        encoding: text encoding for mode ``"w"``.

    Raises:
        WriteError: the folder is missing or not writable, the file exists and ``overwrite`` is False, or the
            disk write fails. The target is untouched in every failure case.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write mode must be 'wb' or 'w', got {mode!r}")
    p = Path(path)
    if not overwrite and p.exists():
        raise WriteError(f"{p}: file exists; not overwritten")
    if p.is_dir():
        raise WriteError(f"{p}: is a directory; cannot write a file there")
    with _temp_beside(p, prefix=f".{p.name}.", suffix=".tmp") as (fd, _tmp):
        kw = {"encoding": encoding, "newline": ""} if mode == "w" else {}
        with os.fdopen(fd, mode, **kw) as f:
            yield f


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for writers that want a file name (meshio, h5py); on a clean exit
    it is renamed to ``path``, on an exception removed. The temporary name keeps the suffix of ``path``."""
    p = Path(path)
    if not overwrite and p.exists():
        raise WriteError(f"{p}: file exists; not overwritten")
    with _temp_beside(p, prefix=f".{p.stem}.", suffix=f".tmp{p.suffix}") as (fd, tmp):
        os.close(fd)
        yield Path(tmp)


@contextlib.contextmanager
def _temp_beside(p: Path, prefix: str, suffix: str) -> Iterator[tuple[int, str]]:
    """Create a temporary file beside ``p`` and yield ``(fd, name)``; on a clean exit rename it to ``p``.

    The one commit protocol of :func:`atomic_write` and :func:`atomic_path`: the temporary file lives in the
    target's folder (so ``os.replace`` stays atomic), gets the permissions of a new file (mkstemp makes 0600) and
    replaces ``p``; on any exception it is removed, and OS errors become WriteError naming ``p``.
    """
    try:
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=p.parent if str(p.parent) else ".")
    except FileNotFoundError:
        raise WriteError(f"{p}: folder {p.parent} does not exist") from None
    except OSError as e:
        raise WriteError(f"{p}: cannot create a file in {p.parent}: {e.strerror}") from e
    ok = False
    try:
        yield fd, tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, p)
        ok = True
    except OSError as e:
        raise WriteError(f"{p}: write failed: {e.strerror or e}") from e
    finally:
        if not ok:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def make_dirs(d: Path, created: list[Path]) -> None:
    """Create folder ``d`` with its missing parents, appending each folder to ``created`` as soon as it exists.

    Appending one by one (not returning a list at the end) lets a caller roll back the folders made before a
    failure. A folder another process creates meanwhile is not recorded, so rollback never removes it.

    Raises:
        WriteError: a folder cannot be created (its path and the OS reason).
    """
    missing = []
    q = d
    while not q.exists():
        missing.append(q)
        if q.parent == q:
            break
        q = q.parent
    for m in reversed(missing):
        try:
            m.mkdir()
        except FileExistsError:
            continue
        except OSError as e:
            raise WriteError(f"{m}: cannot create folder: {e.strerror}") from e
        created.append(m)


def remove_created(files: list[Path], dirs: list[Path]) -> None:
    """Remove ``files``, then the folders ``dirs`` that are empty, newest first; errors are ignored.

    A folder is removed only when empty, so a file the user put there later is never lost.
    """
    for f in reversed(files):
        with contextlib.suppress(OSError):
            f.unlink()
    for d in reversed(dirs):
        with contextlib.suppress(OSError):
            d.rmdir()


class OutputDir:
    """Transaction over an output folder: on failure remove only what this run created.

    Use as a context manager::

        with OutputDir("out/CaseDambreak") as out:
            jbinary.write(out.target("CaseDambreak.bi4"), root)
            with out.open("CaseDambreak.xml", "w") as f: ...

    Args:
        path: the output folder; created (with missing parents) when absent, reused when present.
        overwrite: allow replacing files that existed before this run (they are replaced atomically, one by one;
            a failure after a replacement cannot bring the old content back).
    """

    def __init__(self, path: str | os.PathLike, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self._created_dirs: list[Path] = []
        self._created_files: list[Path] = []
        self._active = False

    def __enter__(self) -> OutputDir:
        if self.path.exists() and not self.path.is_dir():
            raise WriteError(f"{self.path}: exists and is not a folder")
        make_dirs(self.path, self._created_dirs)
        self._active = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._active = False
        if exc_type is not None:
            self.rollback()

    def mkdir(self, name: str | os.PathLike) -> Path:
        """Create a sub-folder (and parents) inside the output folder; remembered for rollback."""
        d = self._inside(name)
        if d.exists() and not d.is_dir():
            raise WriteError(f"{d}: exists and is not a folder")
        make_dirs(d, self._created_dirs)
        return d

    def _inside(self, name: str | os.PathLike) -> Path:
        p = Path(name)
        return p if p.is_absolute() else self.path / p

    def target(self, name: str | os.PathLike) -> Path:
        """Return the path of a file this run will write, after checking the overwrite rule.

        A file that does not exist yet is remembered and removed on rollback; an existing one is refused
        (WriteError) unless ``overwrite`` is True. Its folder is created if needed.
        """
        p = self._inside(name)
        if p.exists():
            if p.is_dir():
                raise WriteError(f"{p}: is a folder; cannot write a file there")
            if p not in self._created_files and not self.overwrite:
                raise WriteError(f"{p}: file exists; refusing to overwrite it (use the overwrite option)")
        else:
            make_dirs(p.parent, self._created_dirs)
            if p not in self._created_files:
                self._created_files.append(p)
        return p

    def open(self, name: str | os.PathLike, mode: str = "wb") -> contextlib.AbstractContextManager[IO[Any]]:
        """Atomically write a file in the folder (see :meth:`target` and :func:`atomic_write`)."""
        return atomic_write(self.target(name), mode)

    @property
    def created_files(self) -> list[Path]:
        """Files this run created (not those it replaced)."""
        return list(self._created_files)

    def rollback(self) -> None:
        """Remove the files and then the (empty) folders this run created; leave everything else alone."""
        remove_created(self._created_files, self._created_dirs)
        self._created_files.clear()
        self._created_dirs.clear()
