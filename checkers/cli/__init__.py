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
"""
