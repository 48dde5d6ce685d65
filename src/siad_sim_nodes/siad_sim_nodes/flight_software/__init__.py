"""Flight software of siad-sim: the deploy logic (pure Python, no ROS; the ROS node wraps it)."""

from .deploy_logic import (
    ALPHA_POLICIES,
    MACH_POLICIES,
    POLICIES,
    Command,
    CommandType,
    DeployLogicParameters,
    DeployStateMachine,
    DeployStatus,
    State,
    Transition,
)

__all__ = [
    "ALPHA_POLICIES",
    "MACH_POLICIES",
    "POLICIES",
    "Command",
    "CommandType",
    "DeployLogicParameters",
    "DeployStateMachine",
    "DeployStatus",
    "State",
    "Transition",
]
