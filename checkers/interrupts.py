"""Ctrl-C, SIGTERM and SIGHUP end a run as an interrupt (exit 130), even inside Z3.

Why this exists: Python's own KeyboardInterrupt is not enough for this toolkit, and each
piece below answers a failure that was seen (``git log -S _Interrupted``, ``-S ctrl_c``):

* **Z3 swallowed Ctrl-C.**  Z3 installs its own SIGINT handler while a query runs and
  turns the signal into ``unknown`` ("interrupted from keyboard"): a Ctrl-C that landed as
  a query ended was lost and the run went on, and could end as "inconclusive".  Its
  handler is turned off (``ctrl_c = False`` on each solver), the signal reaches Python,
  and a watcher thread reading the signal wake-up socket interrupts the running query
  (:func:`_interrupt_z3_on_signals`), so the main thread returns from C and raises.
* **Interrupts dropped by Python.**  A KeyboardInterrupt that lands in a Z3 object's
  ``__del__`` is printed as "Exception ignored" with a traceback, and lost (the run's
  ``sys.unraisablehook`` takes it silently and remembers it); one that lands inside a
  ctypes call comes back as ``ctypes.ArgumentError``.  The first interrupt of a run sets a flag
  (:func:`interrupted`) that the next solver check honours and that
  :func:`checkers.cli.common.entry_point` reads to report 130 rather than a crash.
* **Z3 is imported lazily.**  Loading z3 costs a fraction of a second that commands which
  never use it should not pay, so the solver classes are patched by an import hook
  (:class:`_Z3Hook`) right after ``z3.z3`` is imported, whenever that is (a command
  module's own imports, or an engine's lazy import in the middle of a run).
* SIGTERM and SIGHUP end the run like Ctrl-C (outputs closed, partial summary, 130); a
  SIGINT the caller ignores (``nohup``, a background job) stays ignored.

* **Interrupts held to a chunk's end.**  In the compiled kernel a KeyboardInterrupt at
  any bytecode could land between counting a result and writing its record, inside
  numba's compiler (which swallowed it) or in a thread pool's wait: :class:`ChunkInterrupts`
  holds the signals and the engine checks between chunks (issue 21's kernel Ctrl-C).

* **Interrupts held through a first compile.**  A signal that landed inside numba's
  compiler (in llvmlite's object-cache callback) left the function's code library
  half-built, and every later call in the process failed (issue 27, found by a test's
  SIGALRM on a clean machine).  :func:`deferred_interrupts` holds every signal until the
  compile is done and cached, then raises one ``KeyboardInterrupt``.

* **Interrupts while a command imports.**  A Ctrl-C before :func:`run_interruptible` is
  entered (the first second of ``prove-pairwise`` on a loaded machine, while ``proofs``
  loads z3) printed Python's traceback: the console scripts now enter through
  :mod:`checkers._launch`, which imports the command's module itself and turns that
  interrupt into one line and 130 (issue 32).  ``python -m checkers.cli.NAME`` imports
  the module as ``__main__`` and keeps Python's traceback there.

:func:`run_interruptible` is what :func:`~checkers.cli.common.entry_point` wraps every
command in; :func:`guard_z3_interrupts` installs the Z3 patch (idempotent).  Only the main
thread may install signal handlers: elsewhere Python's own handling applies.

May import: nothing of the project (``checkers.cli`` and any engine may use it).
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.machinery
import signal
import sys
from typing import Iterator

__all__ = ["ChunkInterrupts", "Z3_INTERRUPTED", "deferred_interrupts", "guard_z3_interrupts", "interrupted", "is_interrupt",
           "on_stop_signal", "run_interruptible"]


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
        if not stops & set(data):
            continue
        for hook in list(_STOP_HOOKS):  # compiled loops polling a flag (on_stop_signal)
            with contextlib.suppress(Exception):
                hook()
        z3mod = sys.modules.get("z3.z3")
        if z3mod is not None:
            with contextlib.suppress(Exception):
                z3mod.main_ctx().interrupt()


#: Called by the watcher thread on SIGINT, SIGTERM or SIGHUP (:func:`on_stop_signal`).
_STOP_HOOKS: list = []


@contextlib.contextmanager
def on_stop_signal(hook) -> Iterator[None]:
    """Within the block, ``hook()`` is called from the watcher thread when an interrupt arrives.

    For compiled (numba) loops: Python runs its signal handlers only between bytecodes of
    the main thread, so a loop in native code never sees Ctrl-C (``check-probability
    --fuel 1000000000`` once ignored SIGINT and SIGTERM for minutes).  Such a loop releases
    the GIL (``nogil=True``) and polls a flag that ``hook`` sets; when it returns, the
    main thread raises the KeyboardInterrupt as usual.  The watcher exists under
    :func:`run_interruptible` (every command); elsewhere ``hook`` is never called.
    """
    _STOP_HOOKS.append(hook)
    try:
        yield
    finally:
        _STOP_HOOKS.remove(hook)


def _remember_unraisable_interrupt(previous):
    """A ``sys.unraisablehook`` for the run: a KeyboardInterrupt Python cannot raise (it
    landed in a ``__del__``) sets the flag instead of printing "Exception ignored in ...
    Traceback ..." — the one-line "interrupted" follows; anything else goes to ``previous``."""

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _Interrupted.flag = True
            return
        if _Interrupted.flag and getattr(unraisable.object, "__module__", "").startswith("z3"):
            # a Z3 object the interrupt cut short in its __init__ fails in its __del__
            # ("'BitVecNumRef' object has no attribute 'ctx'"): a consequence, not news
            return
        previous(unraisable)

    return hook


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
    unraisable = sys.unraisablehook
    sys.unraisablehook = _remember_unraisable_interrupt(unraisable)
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
        sys.unraisablehook = unraisable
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


def interrupted() -> bool:
    """Whether the current run has been interrupted (also if Python dropped the exception)."""
    return _Interrupted.flag


def is_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` ends the run as an interrupt: a KeyboardInterrupt, or, once the run
    was interrupted, the error it surfaced as (``ctypes.ArgumentError: argument 1:
    KeyboardInterrupt: SIGINT`` while Z3 builds a term).  An engine that keeps partial
    figures catches ``BaseException`` and re-raises unless this is true, so that an
    interrupt during the encoding still gets its partial summary."""
    return isinstance(exc, KeyboardInterrupt) or (_Interrupted.flag and isinstance(exc, Exception))


@contextlib.contextmanager
def run_interruptible() -> Iterator[None]:
    """The run's interrupt handling: SIGTERM/SIGHUP as Ctrl-C, interrupts remembered, Z3
    interruptible (the patch is installed before the block)."""
    guard_z3_interrupts()
    with _terminations_interrupt(), _interrupts_remembered():
        yield


def guard_z3_interrupts() -> None:
    """Make Ctrl-C during a Z3 query a :class:`KeyboardInterrupt` (idempotent)."""
    module = sys.modules.get("z3.z3")
    if module is not None:
        _patch_z3(module)
    elif _Z3_HOOK not in sys.meta_path:
        sys.meta_path.insert(0, _Z3_HOOK)


class ChunkInterrupts:
    """Ctrl-C (SIGINT, SIGTERM, SIGHUP) held until the engine reaches the end of a chunk.

    A ``KeyboardInterrupt`` raised at any bytecode can land between counting a result and
    writing its record (the summary would count one the records file lacks), inside
    numba's compiler (which can swallow it: the run went on to its end), or in a thread
    pool's wait.  Within this context the signals only set :attr:`pending`; the engine
    calls :meth:`check` between chunks (or records), which raises ``KeyboardInterrupt``
    there.  A second signal raises at once (the user insists).  Signal handlers belong to
    the main thread: elsewhere this does nothing and interrupts arrive as usual.
    """

    SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")

    def __init__(self, *, insist: bool = True) -> None:
        #: ``insist``: a second signal raises at once.  Off where raising can only do harm
        #: (:func:`deferred_interrupts`: inside numba's compiler).
        self.insist = insist
        self.pending = False
        self._saved: dict = {}

    def _hold(self, signum, frame) -> None:  # noqa: ARG002 - signal API
        if self.pending and self.insist:
            raise KeyboardInterrupt("interrupted twice")
        self.pending = True

    def check(self, *_ignored) -> None:
        """Raise ``KeyboardInterrupt`` if a signal arrived (usable as an ``on_finished`` callback),
        also one that came before this context and that Python dropped (:func:`interrupted`)."""
        if self.pending or interrupted():
            raise KeyboardInterrupt("interrupted")

    def __enter__(self) -> "ChunkInterrupts":
        for name in self.SIGNALS:
            sig = getattr(signal, name, None)
            if sig is None:
                continue
            try:
                previous = signal.getsignal(sig)
                if previous is signal.SIG_IGN:  # nohup, a background job: stays ignored
                    continue
                signal.signal(sig, self._hold)
            except (ValueError, OSError):  # not the main thread
                continue
            self._saved[sig] = previous
        return self

    def __exit__(self, *exc) -> None:
        for sig, previous in self._saved.items():
            try:
                signal.signal(sig, previous)
            except (ValueError, OSError, TypeError):  # pragma: no cover - restored from the main thread
                pass
        self._saved.clear()


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP held for the whole block, then raised as one
    ``KeyboardInterrupt`` after it (however many arrived).

    For numba's first compile of a kernel: an exception raised inside the compiler lands in
    llvmlite's C callbacks and leaves the function's code library half-built, so that every
    later call in the process fails ("no compiled object yet for <Library ...>"; issue 27).
    A compile takes seconds, so holding the signal that long is the lesser harm.  Only the
    main thread can hold signals; elsewhere this only raises afterwards for a signal that
    arrived.
    """
    held = ChunkInterrupts(insist=False)
    try:
        with held:
            yield
    finally:
        if held.pending:  # also when the block failed: the run was interrupted all the same
            _Interrupted.flag = True
    held.check()
