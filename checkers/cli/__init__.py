"""Command-line front ends: one module per command.

``check_safety``       check-safety (engines chosen by :mod:`checkers.explore`)
``all_priorities``     check-safety --all-priorities
``smt``                check-safety --engine smt (Z3 bounded model checking)
``check_trace``        check-trace
``show_trace``         show-trace
``compare_resolvers``  compare-resolvers
``prove_pairwise``     prove-pairwise
``common``             one-line errors, exit codes, argument types

These are the only modules that know argparse and exit codes.  May import everything.
The commands run the functions of :mod:`checkers.api`; :data:`FLAGS` is how they spell the
options those name in messages (``sample`` is ``--sample``, ``records`` ``--results, --oracle``).
"""

from checkers.vocabulary import OPTION_NAMES

__all__ = ["FLAGS"]

#: How the commands spell the options that messages name (:func:`checkers.engines.base.spell`).
FLAGS = {**{name: "--" + name.replace("_", "-") for name in OPTION_NAMES},
         "records": "--results, --oracle", "max_violations": "--max-traces", "indices": "--sample"}
