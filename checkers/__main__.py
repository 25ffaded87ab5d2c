import runpy

# `python -m checkers` is check-safety (the command-line module owns sys.exit).
runpy.run_module("checkers.cli.check_safety", run_name="__main__", alter_sys=True)
