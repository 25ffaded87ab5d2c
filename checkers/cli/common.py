"""What every command shares: the exit-status contract, one-line errors, safe outputs.

The contract (README, "Exit status and errors"), kept by :func:`entry_point` and the
helpers below for every command:

* ``0`` the property holds, ``1`` a violation was found, ``3`` inconclusive;
* ``2`` a usage or input error: ONE line on stderr naming the problem, no traceback,
  and no file that was on disk before the command started is changed — every option and
  output path is checked before any output is opened (:func:`check_output_file`,
  :func:`check_output_dir`, :func:`check_distinct`), and outputs are written to a
  temporary file renamed into place once complete (:class:`AtomicText`,
  :func:`atomic_path`);
* ``130`` interrupted (Ctrl-C, SIGTERM, SIGHUP): a partial summary, never a HOLDS verdict.

A closed pipe (``check-safety --results /dev/stdout | head -1``) stops the output, never
the verdict: :class:`AtomicText` and :func:`emit` drop what can no longer be read, and a
``BrokenPipeError`` that escapes a command is "inconclusive" (3), never "holds" (0).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.abc
import importlib.machinery
import math
import os
import signal
import stat
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, TypeVar

from models.errors import AAMError, OptionError

__all__ = [
    "EXIT_HOLDS",
    "EXIT_VIOLATION",
    "EXIT_USAGE",
    "EXIT_INCONCLUSIVE",
    "EXIT_INTERRUPTED",
    "Parser",
    "entry_point",
    "int_at_least",
    "positive_int",
    "nonnegative_int",
    "positive_float",
    "check_seconds",
    "check_output_file",
    "check_output_dir",
    "check_distinct",
    "AtomicText",
    "atomic_path",
    "emit",
    "one_line",
    "guard_z3_interrupts",
]

#: Model-checker convention.
EXIT_HOLDS = 0
EXIT_VIOLATION = 1
EXIT_USAGE = 2
#: Neither holds nor violated: a solver answered unknown, an oracle contradiction, a crash.
EXIT_INCONCLUSIVE = 3
#: Interrupted by Ctrl-C (128 + SIGINT), also used for SIGTERM and SIGHUP.
EXIT_INTERRUPTED = 130

T = TypeVar("T")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)}\n")


def one_line(text: object) -> str:
    """``text`` on a single line (a message from a library may span several)."""
    return " ".join(str(text).split())


# -- argument types ---------------------------------------------------------------------
def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers ``≥ minimum``, with a one-line reason."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be ≥ {minimum}")
        return value

    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def check_seconds(value: float, *, option: str) -> float:
    """``value`` if it is a finite number of seconds > 0; else :class:`OptionError` naming ``option``.

    (For options parsed as ``float``: ``nan``, ``inf`` and ``-1`` parse, and a solver then
    fails deep inside with a traceback.)
    """
    if not math.isfinite(value) or value <= 0:
        raise OptionError(f"{option} must be > 0 and finite, got {value}")
    return value


def positive_float(text: str) -> float:
    """An argparse ``type``: a finite number > 0 (seconds); ``nan``, ``inf`` and ``-1`` are refused."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


# -- output paths, checked before anything is opened -----------------------------------
def _probe_directory(directory: Path, what: str) -> None:
    """Create and remove a file in ``directory``: the only sure test that it takes new files
    (``os.access`` says yes to root in ``/proc``)."""
    try:
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".aam-probe-")
    except OSError as exc:
        raise OptionError(f"{what}: cannot create files in {directory}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def _special(path: Path) -> bool:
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
    Nothing is created or changed.
    """
    text = os.fspath(path)
    what = f"cannot write {option} {text}"
    if not text:
        raise OptionError(f"{option}: empty file name")
    if _special(Path(text)):  # before resolving: /dev/stdout resolves to /proc/PID/fd/pipe:[…]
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
        raise OptionError(f"{what}: directory {parent} does not exist")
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
        raise OptionError(f"{what}: {existing} is not a directory")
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
        if _special(Path(path)):
            continue
        for other, opath in outs[i + 1 :]:
            if _same(path, opath):
                raise OptionError(f"{name} and {other} are the same file ({path}): one would destroy the other")
        for other, ipath in ins:
            if _same(path, ipath):
                raise OptionError(f"{name} {path} is the {other} input: it would be overwritten")


# -- writing: atomic, and a closed pipe is not an error ---------------------------------
def _silence_stdout() -> None:
    """The reader of stdout went away: send the rest to /dev/null (so the interpreter's
    final flush does not fail either)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # pragma: no cover - stdout replaced (tests)
        pass


def emit(text: str, *, file=None) -> bool:
    """Print ``text`` (a line) to stdout; ``False`` if the reader has gone away (broken pipe)."""
    stream = sys.stdout if file is None else file
    try:
        print(text, file=stream, flush=True)
    except BrokenPipeError:
        if stream is sys.stdout:
            _silence_stdout()
        return False
    return True


def _new_file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


class AtomicText:
    """A text output written to a temporary file next to ``path`` and renamed over it by
    :meth:`commit` (an existing file keeps its content until then; :meth:`discard`, or an
    exception out of the ``with`` block, leaves it untouched).  A device or pipe
    (``/dev/stdout``) is written in place, line-buffered; when its reader goes away the
    rest is dropped and :attr:`broken` is set — the run goes on to its verdict.

    Call :func:`check_output_file` first (the constructor does it again).
    """

    def __init__(self, path: str | os.PathLike, *, option: str) -> None:
        self.target = check_output_file(path, option=option)
        self.option = option
        self.broken = False
        self._tmp: str | None = None
        if _special(self.target):
            self._file = open(self.target, "w", buffering=1)
        else:
            fd, self._tmp = tempfile.mkstemp(dir=self.target.parent, prefix=f".{self.target.name}.", suffix=".tmp")
            self._file = os.fdopen(fd, "w")

    def write(self, text: str) -> None:
        if self.broken:
            return
        try:
            self._file.write(text)
        except BrokenPipeError:
            self.broken = True

    def commit(self) -> Path:
        """Close and rename into place (idempotent)."""
        if self._file.closed:
            return self.target
        try:
            self._file.close()
        except BrokenPipeError:
            self.broken = True
        if self._tmp is not None:
            try:
                mode = stat.S_IMODE(os.stat(self.target).st_mode) if self.target.exists() else _new_file_mode()
                os.chmod(self._tmp, mode)
                os.replace(self._tmp, self.target)
            except BaseException:
                self.discard()
                raise
            self._tmp = None
        return self.target

    def discard(self) -> None:
        """Close and remove the temporary file; the target is as it was."""
        with contextlib.suppress(OSError):
            self._file.close()
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)
            self._tmp = None

    def __enter__(self) -> "AtomicText":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, option: str) -> Iterator[Path]:
    """A temporary path (same directory, same suffix) for a writer that takes a file name
    (matplotlib, PIL); renamed over ``path`` when the block ends without an exception.
    A device such as ``/dev/null`` is handed over as it is."""
    target = check_output_file(path, option=option)
    if _special(target):
        yield target
        return
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=target.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        mode = stat.S_IMODE(os.stat(target).st_mode) if target.exists() else _new_file_mode()
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


# -- signals ----------------------------------------------------------------------------
class _Interrupted:
    """Set by the first interrupt of a run.  A KeyboardInterrupt can land where Python drops
    it (a Z3 object's ``__del__``: "Exception ignored") or turns it into another error
    (``ctypes.ArgumentError``); the flag keeps the interrupt from being lost either way."""

    flag = False


def _raise_interrupt(signum, frame):  # noqa: ARG001 - signal API
    _Interrupted.flag = True
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _interrupt_z3_on_signals(receiver) -> None:
    """The watcher thread: a signal's byte on the wake-up socket interrupts a running Z3
    query (Z3's own Ctrl-C handler is off, see :func:`_patch_z3`), so the main thread
    returns from C and raises the KeyboardInterrupt at once."""
    stops = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    while True:
        try:
            data = receiver.recv(64)
        except OSError:
            return
        if not data:
            return
        z3mod = sys.modules.get("z3.z3")
        if z3mod is not None and stops & set(data):
            with contextlib.suppress(Exception):
                z3mod.main_ctx().interrupt()


@contextlib.contextmanager
def _interrupts_remembered() -> Iterator[None]:
    """Ctrl-C raises KeyboardInterrupt as usual, and is remembered (:class:`_Interrupted`);
    a Z3 query under way is interrupted by a watcher thread.  A SIGINT the caller ignores
    (``nohup``, a background job) stays ignored."""
    import socket
    import threading

    _Interrupted.flag = False
    previous = wakeup = None
    receiver = sender = None
    try:
        previous = signal.getsignal(signal.SIGINT)
        if previous is signal.default_int_handler:
            signal.signal(signal.SIGINT, _raise_interrupt)
        receiver, sender = socket.socketpair()
        sender.setblocking(False)
        wakeup = signal.set_wakeup_fd(sender.fileno(), warn_on_full_buffer=False)
        threading.Thread(target=_interrupt_z3_on_signals, args=(receiver,), name="z3-interrupt", daemon=True).start()
    except (ValueError, OSError):  # not the main thread: Python's own handling only
        pass
    try:
        yield
    finally:
        with contextlib.suppress(ValueError, OSError):
            if wakeup is not None:
                signal.set_wakeup_fd(wakeup)
            if previous is signal.default_int_handler:
                signal.signal(signal.SIGINT, previous)
        for sock in (sender, receiver):
            if sock is not None:
                with contextlib.suppress(OSError):
                    sock.shutdown(socket.SHUT_RDWR)
                sock.close()


@contextlib.contextmanager
def _terminations_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP end the run like Ctrl-C: outputs closed, partial summary, 130.
    (Only the main thread may install handlers: elsewhere this does nothing.)"""
    saved = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        try:
            saved[sig] = signal.signal(sig, _raise_interrupt)
        except (ValueError, OSError):  # not the main thread
            pass
    try:
        yield
    finally:
        for sig, handler in saved.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(sig, handler)


#: Z3's own Ctrl-C handler turns an interrupt into ``unknown`` with this reason and the
#: run would go on (and could be reported inconclusive): we make it an interrupt again.
Z3_INTERRUPTED = "interrupted from keyboard"


def _patch_z3(module) -> None:
    for name in ("Solver", "Optimize"):
        cls = getattr(module, name, None)
        if cls is None or getattr(cls.check, "_aam_interrupts", False):
            continue
        original = cls.check

        def check(self, *args, _original=original, **kwargs):
            if _Interrupted.flag:  # an interrupt Python dropped (in a __del__): honour it now
                raise KeyboardInterrupt("interrupted")
            # Z3's own SIGINT handler would swallow a Ctrl-C that lands as a query ends;
            # with it off the signal reaches Python, and the watcher thread interrupts Z3.
            with contextlib.suppress(Exception):
                self.set("ctrl_c", False)
            result = _original(self, *args, **kwargs)
            if str(result) == "unknown" and self.reason_unknown() == Z3_INTERRUPTED:
                _Interrupted.flag = True
                raise KeyboardInterrupt(Z3_INTERRUPTED)
            if _Interrupted.flag:
                raise KeyboardInterrupt("interrupted")
            return result

        check._aam_interrupts = True  # type: ignore[attr-defined]
        check.__doc__ = original.__doc__
        cls.check = check


class _Z3Hook(importlib.abc.MetaPathFinder):
    """Patches ``z3.z3`` right after it is imported (z3 loads in a fraction of a second,
    too much to pay in commands that never use it)."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "z3.z3":
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            return None
        loader = spec.loader
        exec_module = loader.exec_module

        def exec_and_patch(module):
            exec_module(module)
            _patch_z3(module)

        loader.exec_module = exec_and_patch  # type: ignore[method-assign]
        return spec


_Z3_HOOK = _Z3Hook()


def guard_z3_interrupts() -> None:
    """Make Ctrl-C during a Z3 query a :class:`KeyboardInterrupt` (idempotent)."""
    module = sys.modules.get("z3.z3")
    if module is not None:
        _patch_z3(module)
    elif _Z3_HOOK not in sys.meta_path:
        sys.meta_path.insert(0, _Z3_HOOK)


# -- the entry point --------------------------------------------------------------------
def entry_point(prog: str, main: Callable[[list[str] | None], int]) -> Callable[[list[str] | None], int]:
    """Wrap ``main`` so that every way out keeps the exit-status contract.

    Bad input (:class:`AAMError`, argparse) is one line and 2; an :class:`OSError` (a disk
    full, an unreadable file nobody checked) one line and 2; an interrupt one line and 130;
    a closed stdout before the verdict 3; any other exception is a bug: its traceback, a
    last line saying so, and 3 — never 1, which would read as "violation found".
    """

    def run(argv: list[str] | None = None) -> int:
        guard_z3_interrupts()
        with _terminations_interrupt(), _interrupts_remembered():
            try:
                return main(argv)
            except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
                if exc.code is None:
                    return EXIT_HOLDS
                if isinstance(exc.code, int):
                    return exc.code
                print(f"{prog}: error: {one_line(exc.code)}", file=sys.stderr)
                return EXIT_USAGE
            except AAMError as exc:
                print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
                return EXIT_USAGE
            except KeyboardInterrupt:
                print(f"{prog}: interrupted", file=sys.stderr)
                return EXIT_INTERRUPTED
            except BrokenPipeError:  # stdout closed before the verdict was printed
                _silence_stdout()
                print(f"{prog}: output closed before the verdict (broken pipe)", file=sys.stderr)
                return EXIT_INCONCLUSIVE
            except MemoryError:
                print(f"{prog}: error: out of memory", file=sys.stderr)
                return EXIT_INCONCLUSIVE
            except OSError as exc:
                where = f" {exc.filename}" if exc.filename else ""
                print(f"{prog}: error:{where} {one_line(exc.strerror or exc)}", file=sys.stderr)
                return EXIT_USAGE
            except Exception:  # a bug: keep its traceback, but never exit 1 ("violation")
                if _Interrupted.flag:  # the interrupt surfaced as another error (ctypes.ArgumentError)
                    print(f"{prog}: interrupted", file=sys.stderr)
                    return EXIT_INTERRUPTED
                import traceback

                traceback.print_exc()
                print(f"{prog}: internal error (a bug, please report it): no verdict", file=sys.stderr)
                return EXIT_INCONCLUSIVE

    run.__doc__ = main.__doc__
    return run
