"""``python -m simulator.sitl``: see :mod:`simulator.sitl.cli`."""

import sys

from simulator.sitl.cli import main

if __name__ == "__main__":
    sys.exit(main())
