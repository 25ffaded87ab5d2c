"""The console scripts' entry: import a command's module, then run its ``main``.

Why this exists: a console script generated from ``check-safety = "checkers.cli.check_safety:main"``
imports the command's module before anything of the command runs, and that import takes
seconds on a loaded machine (numpy, numba, z3).  A Ctrl-C then raised ``KeyboardInterrupt``
outside :func:`checkers.cli.common.entry_point` and printed Python's traceback.  The
scripts name this module instead (``check-safety = "checkers._launch:check_safety"``):
it imports nothing of the project at load, so the import of the command happens inside
:func:`launch`, where an interrupt is one line (``check-safety: interrupted``) and exit
status 130, as everywhere else (docs/errors.md).

Any command module ``checkers.cli.NAME`` with a ``main`` is reachable as the attribute
``NAME`` (PEP 562), so a new command needs one line in ``[project.scripts]`` and nothing
here.  Left uncovered: the interpreter's own start-up and the import of this module (a few
milliseconds), and ``python -m checkers.cli.NAME``, which imports the module as ``__main__``.

May import: nothing of the project at load (the command module, lazily).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Callable

__all__ = ["EXIT_INTERRUPTED", "launch", "command_module"]

#: 128 + SIGINT; the same value as :data:`checkers.cli.common.EXIT_INTERRUPTED` (a test pins
#: them together), spelled here because importing that module is what may be interrupted.
EXIT_INTERRUPTED = 130

_CLI = Path(__file__).resolve().parent / "cli"


def command_module(name: str) -> str:
    """The module of the command whose entry attribute is ``name`` (``check_safety`` ->
    ``checkers.cli.check_safety``).

    Raises
    ------
    AttributeError
        ``name`` is not a command module of :mod:`checkers.cli`.
    """
    if not name.isidentifier() or name.startswith("_") or name == "common" or not (_CLI / f"{name}.py").is_file():
        raise AttributeError(f"module 'checkers._launch' has no command {name!r}")
    return f"checkers.cli.{name}"


def launch(name: str, argv: list[str] | None = None) -> int:
    """Import the command ``name`` (``check_safety``) and return its ``main(argv)``.

    Parameters
    ----------
    name
        The command's module name in :mod:`checkers.cli`.
    argv
        The arguments (``None``: ``sys.argv[1:]``, as a console script passes).

    Returns
    -------
    int
        The command's exit status; :data:`EXIT_INTERRUPTED` if the import was interrupted.
    """
    module = command_module(name)
    try:
        main: Callable[[list[str] | None], int] = importlib.import_module(module).main
    except KeyboardInterrupt:
        print(f"{name.replace('_', '-')}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return main(argv)


def __getattr__(name: str) -> Callable[..., int]:
    # PEP 562: `from checkers._launch import check_safety`, as the console scripts do.
    command_module(name)

    def run(argv: list[str] | None = None) -> int:
        return launch(name, argv)

    run.__name__ = run.__qualname__ = name
    run.__doc__ = f"``{name.replace('_', '-')}``: :func:`launch` of ``{command_module(name)}``."
    return run
