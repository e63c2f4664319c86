"""``python -m pushsim``: the command line."""

import sys

from pushsim.sim.cli import main

if __name__ == "__main__":
    sys.exit(main())
