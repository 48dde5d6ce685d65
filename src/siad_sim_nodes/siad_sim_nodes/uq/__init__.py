"""Uncertainty quantification of M_alpha=10 (`siad-sim uq`, docs/uq.md).

    from siad_sim_nodes.uq import load_spec, run_uq, write
    run = run_uq(load_spec())          # the packaged default inputs (default_uncertainties.yaml)
    write(run, "uq")                   # cases.csv, summary.json, report.md, plots

spec (the input file and its bases), run (Latin-hypercube and one-at-a-time cases on the
batch engine), analysis (percentiles, tornado, first-order Sobol), report (files).
"""

from .report import summarize, write
from .run import UqRun, build_cases, run_uq
from .spec import UqSpec, load_spec

__all__ = ["UqRun", "UqSpec", "build_cases", "load_spec", "run_uq", "summarize", "write"]
