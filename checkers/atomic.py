"""The one atomic writer: outputs checked before anything is opened, then written whole or not at all.

A failing command changes no file that was on disk before it started (README, "Exit
status and errors").  Every output of the toolkit — ``--results``, traces, ``--html``,
figures, ``export-model -o``, ``design-rules``' folder — goes through here:

* :func:`check_output_file`, :func:`check_output_dir`, :func:`check_distinct` refuse an
  output before the run starts (one-line :class:`~models.errors.OptionError`);
* the writers stage the content in a temporary file next to the target and rename it
  over the target once complete, or remove it on failure: :class:`AtomicText` (a
  stream), :func:`write_text` (a string), :func:`atomic_path` (a library that takes a file
  name: matplotlib, PIL), :class:`AtomicFiles` (several files renamed together);
* a device or pipe (``/dev/stdout``, ``/dev/null``, a FIFO) is written in place, and a
  stream whose reader has gone away drops the rest (:attr:`AtomicText.broken`).

A replaced file keeps its permission bits; a new one gets ``0o666 & ~umask``, as
``open`` would give it.  The staging, renaming and clean-up are :func:`_stage`,
:func:`_install` and :func:`_remove`: every writer above is built from those three.

May import: ``models`` only (``checkers.traces``, ``checkers.design`` and ``checkers.cli``
use it).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping

from models.errors import OptionError, verbatim

__all__ = [
    "check_output_file",
    "check_output_dir",
    "check_distinct",
    "is_device",
    "AtomicText",
    "AtomicFiles",
    "atomic_path",
    "write_text",
]


# -- output paths, checked before anything is opened -----------------------------------
def _probe_directory(directory: Path, what: str) -> None:
    """Create and remove a file in ``directory``: the only sure test that it takes new files
    (``os.access`` says yes to root in ``/proc``)."""
    try:
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".aam-probe-")
    except OSError as exc:
        raise OptionError(f"{what}: cannot create files in {verbatim(directory)}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def is_device(path: str | os.PathLike) -> bool:
    """A character device or a pipe (``/dev/stdout``, ``/dev/null``, a FIFO): written in place."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)


def check_output_file(path: str | os.PathLike, *, option: str) -> Path:
    """The resolved path an output file ``option`` will be written to; refuse it first.

    Refused (:class:`OptionError`, one line): an empty name, a directory, a missing parent
    directory, a directory that does not take new files (``/proc``, read-only), an existing
    file that cannot be written.  ``/dev/stdout``, ``/dev/null`` and FIFOs are accepted and
    written in place; anything else is written next to the target and renamed over it.
    Nothing is created or changed.  Cost: a few ``stat`` calls and one probe file.
    """
    text = os.fspath(path)
    what = f"cannot write {option} {verbatim(text)}"
    if not text:
        raise OptionError(f"{option}: empty file name")
    if is_device(text):  # before resolving: /dev/stdout resolves to /proc/PID/fd/pipe:[…]
        if not os.access(text, os.W_OK):
            raise OptionError(f"{what}: not writable")
        return Path(text)
    target = Path(os.path.realpath(text))  # a symlink's target is what gets replaced
    if target.is_dir():
        raise OptionError(f"{what}: is a directory")
    if target.exists():
        if not target.is_file():
            raise OptionError(f"{what}: not a regular file")
        if not os.access(target, os.W_OK):
            raise OptionError(f"{what}: permission denied")
    parent = target.parent
    if not parent.is_dir():
        raise OptionError(f"{what}: directory {verbatim(parent)} does not exist")
    _probe_directory(parent, what)
    return target


def check_output_dir(path: str | os.PathLike, *, option: str) -> Path:
    """The resolved directory ``option`` will write files into, which may not exist yet.

    Refused: an empty name, an existing non-directory, a path under a non-directory, a
    directory (or nearest existing ancestor) that does not take new files.  Nothing is
    created: the caller makes the directory when it writes its first file.
    """
    text = os.fspath(path)
    what = f"cannot write into {option} {text}"
    if not text:
        raise OptionError(f"{option}: empty directory name")
    target = Path(os.path.realpath(text))
    if target.exists() and not target.is_dir():
        raise OptionError(f"{what}: exists and is not a directory")
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OptionError(f"{what}: {verbatim(existing)} is not a directory")
    _probe_directory(existing, what)
    return target


def _same(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_distinct(*, outputs: Mapping[str, Any], inputs: Mapping[str, Any] | None = None) -> None:
    """Refuse an output that is another output or one of the inputs (``--store X --results X``
    would truncate the store; ``--results rules.toml`` the rules).  ``None`` values are skipped;
    the keys name the options in the message.  Device files (``/dev/null``) may be shared.
    """
    outs = [(k, v) for k, v in outputs.items() if v is not None]
    ins = [(k, v) for k, v in (inputs or {}).items() if v is not None and os.path.exists(v)]
    for i, (name, path) in enumerate(outs):
        if is_device(path):
            continue
        for other, opath in outs[i + 1 :]:
            if _same(path, opath):
                raise OptionError(f"{name} and {other} are the same file ({verbatim(path)}): one would destroy the other")
        for other, ipath in ins:
            if _same(path, ipath):
                raise OptionError(f"{name} {verbatim(path)} is also an input ({other}): it would be overwritten")


# -- the three steps every writer is made of ------------------------------------------------
def _stage(target: Path, *, keep_suffix: bool = False) -> tuple[int, str]:
    """A new temporary file next to ``target`` (same directory, so the rename is atomic):
    ``(fd, name)``.  ``keep_suffix`` ends its name like the target's (``.png``), for
    libraries that choose the format from the file name."""
    suffix = target.suffix if keep_suffix else ".tmp"
    return tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=suffix)


def _new_file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _install(tmp: str | os.PathLike, target: Path) -> None:
    """Rename the complete ``tmp`` over ``target``, with the target's permission bits (or a
    new file's); ``tmp`` is removed if that fails."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode) if target.exists() else _new_file_mode()
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        _remove(tmp)
        raise


def _remove(tmp: str | os.PathLike | None) -> None:
    if tmp is not None:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


# -- the writers ---------------------------------------------------------------------------
class _WholeOrNothing:
    """A ``with`` block commits what it wrote when it ends normally and discards it on an exception."""

    def commit(self):  # pragma: no cover - each writer defines it
        raise NotImplementedError

    def discard(self) -> None:  # pragma: no cover
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


class AtomicText(_WholeOrNothing):
    """A text output written to a temporary file next to ``path`` and renamed over it by
    :meth:`commit` (an existing file keeps its content until then; :meth:`discard`, or an
    exception out of the ``with`` block, leaves it untouched).  A device or pipe
    (``/dev/stdout``) is written in place, line-buffered; when its reader goes away the
    rest is dropped and :attr:`broken` is set — the run goes on to its verdict.

    ``option`` names the command-line option: the path is checked by
    :func:`check_output_file` (call it first too, before the run).  ``option=None`` (a
    library call) skips the check: errors are then the operating system's ``OSError``.
    """

    def __init__(self, path: str | os.PathLike, *, option: str | None) -> None:
        self.target = check_output_file(path, option=option) if option is not None else Path(path)
        self.option = option
        self.broken = False
        self._tmp: str | None = None
        if is_device(self.target):
            self._file = open(self.target, "w", buffering=1)
        else:
            fd, self._tmp = _stage(self.target)
            self._file = os.fdopen(fd, "w")

    def write(self, text: str) -> None:
        if self.broken:
            return
        try:
            self._file.write(text)
        except BrokenPipeError:
            self.broken = True
        except OSError as exc:  # a full disk (/dev/full): name the file, as every error does
            self.discard()
            raise self._named(exc) from None

    def _named(self, exc: OSError) -> Exception:
        """``exc`` naming the target: an :class:`OptionError` ``cannot write OPTION PATH: REASON``
        (or, for a library call without ``option``, the ``OSError`` with its ``filename`` set)."""
        reason = exc.strerror or str(exc)
        if self.option is not None:
            return OptionError(f"cannot write {self.option} {verbatim(self.target)}: {reason}")
        return OSError(exc.errno, reason, str(self.target))

    def commit(self) -> Path:
        """Close and rename into place (idempotent)."""
        if self._file.closed:
            return self.target
        try:
            self._file.close()
        except BrokenPipeError:
            self.broken = True
        except OSError as exc:  # the last buffer did not fit (/dev/full, a full disk)
            self.discard()
            raise self._named(exc) from None
        except BaseException:
            self.discard()
            raise
        if self._tmp is not None:
            tmp, self._tmp = self._tmp, None
            _install(tmp, self.target)
        return self.target

    def discard(self) -> None:
        """Close and remove the temporary file; the target is as it was."""
        with contextlib.suppress(OSError):
            self._file.close()
        _remove(self._tmp)
        self._tmp = None


def write_text(path: str | os.PathLike, text: str, *, option: str | None = None) -> Path:
    """Write ``text`` to ``path`` whole or not at all; the path written.

    With ``option`` the path is checked first and a failure while writing (a full disk)
    is an :class:`OptionError` ``cannot write OPTION PATH: REASON``; without, the
    ``OSError`` is raised as it is.  Cost: one temporary file and one rename.
    """
    try:
        with AtomicText(path, option=option) as out:
            out.write(text)
    except OSError as exc:
        if option is None:
            raise
        raise OptionError(f"cannot write {option} {verbatim(os.fspath(path))}: {exc.strerror or exc}") from None
    return out.target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, option: str) -> Iterator[Path]:
    """A temporary path (same directory, same suffix) for a writer that takes a file name
    (matplotlib, PIL); renamed over ``path`` when the block ends without an exception.
    A device such as ``/dev/null`` is handed over as it is."""
    target = check_output_file(path, option=option)
    if is_device(target):
        yield target
        return
    fd, tmp = _stage(target, keep_suffix=True)
    os.close(fd)
    try:
        yield Path(tmp)
    except BaseException:
        _remove(tmp)
        raise
    _install(tmp, target)


class AtomicFiles(_WholeOrNothing):
    """Several files in ``directory`` renamed into place together once all are written.

    :meth:`path` hands out a temporary path for each name (its suffix kept); leaving the
    ``with`` block without an exception renames them all (:meth:`commit`), an exception
    removes them all (:meth:`discard`), so a failed or interrupted run leaves the files of
    an earlier one as they were.  The directory is created if missing.
    """

    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self._staged: list[tuple[str, Path]] = []
        #: The files renamed into place by :meth:`commit`, in staging order.
        self.written: list[Path] = []

    def path(self, name: str) -> Path:
        """A temporary path that becomes ``directory / name`` at :meth:`commit`."""
        target = self.directory / name
        fd, tmp = _stage(target, keep_suffix=True)
        os.close(fd)
        self._staged.append((tmp, target))
        return Path(tmp)

    def commit(self) -> list[Path]:
        """Rename every staged file into place, in the order they were staged; the targets."""
        staged, self._staged = self._staged, []
        try:
            for k, (tmp, target) in enumerate(staged):
                _install(tmp, target)
        except BaseException:
            for tmp, _ in staged[k + 1 :]:
                _remove(tmp)
            raise
        self.written += [target for _, target in staged]
        return [target for _, target in staged]

    def discard(self) -> None:
        for tmp, _ in self._staged:
            _remove(tmp)
        self._staged = []
