"""`python -m siad_sim_nodes.cli`: the siad-sim command line."""

import sys

from . import main

sys.exit(main())
