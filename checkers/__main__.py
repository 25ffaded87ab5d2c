import sys

try:  # Ctrl-C while the modules load (a second or so) is an interrupt too, not a traceback
    from checkers.cli.check_safety import main
except KeyboardInterrupt:
    print("check-safety: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
