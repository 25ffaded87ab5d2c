import sys

from checkers.cli.check_safety import main

sys.exit(main())
