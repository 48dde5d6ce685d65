"""siad-sim physics core: plain numpy/scipy, no ROS, Rerun, MCAP or plotting imports.

One concern per module: atmosphere, aerodynamics (static tables), damping
(C_mq and the SIAD parameterizations), vehicle (mass properties, inflation,
blending), trajectory (Eqs. 1-3), pitch (Eqs. 4-9), metrics, simulation (one
case end to end) and validation (Cauchy-Euler, Eqs. 10-14).
"""

from typing import TYPE_CHECKING

from ..errors import ConfigurationError, IntegrationError, SiadSimError, TableError

# Lazy (PEP 562): `import siad_sim_nodes.core.sensors` must not import scipy through
# simulation -> pitch (0.5 s of every flight-software process's start-up, measured).
_EXPORTS = {
    "DampingParameterization": "damping",
    "ConfigurationError": None,
    "IntegrationError": None,
    "SiadSimError": None,
    "TableError": None,
    "CaseConfig": "simulation",
    "CaseResult": "simulation",
    "InitialState": "simulation",
    "run_case": "simulation",
    "EndConditions": "trajectory",
}

if TYPE_CHECKING:
    from ..errors import ConfigurationError, IntegrationError, SiadSimError, TableError
    from .damping import DampingParameterization
    from .simulation import CaseConfig, CaseResult, InitialState, run_case
    from .trajectory import EndConditions


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    module = _EXPORTS[name]
    source = (
        importlib.import_module(f".{module}", __name__)
        if module
        else importlib.import_module("..errors", __name__)
    )
    return getattr(source, name)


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
