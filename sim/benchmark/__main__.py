"""``python -m sim.benchmark``."""

import sys

from sim.benchmark import main

sys.exit(main())
