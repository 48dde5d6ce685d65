"""`python -m siad_sim_nodes`: the siad-sim command line (same as `siad-sim`)."""

import sys

from .cli import main

sys.exit(main())
