"""siad-sim physics core: plain numpy/scipy, no ROS, Rerun, MCAP or plotting imports.

One concern per module: atmosphere, aerodynamics (static tables), damping
(C_mq and the SIAD parameterizations), vehicle (mass properties, inflation,
blending), trajectory (Eqs. 1-3), pitch (Eqs. 4-9), metrics, simulation (one
case end to end) and validation (Cauchy-Euler, Eqs. 10-14).
"""

from ..errors import ConfigurationError, IntegrationError, SiadSimError, TableError
from .damping import DampingParameterization
from .simulation import CaseConfig, CaseResult, InitialState, run_case
from .trajectory import EndConditions

__all__ = [
    "CaseConfig",
    "CaseResult",
    "ConfigurationError",
    "DampingParameterization",
    "EndConditions",
    "InitialState",
    "IntegrationError",
    "SiadSimError",
    "TableError",
    "run_case",
]
