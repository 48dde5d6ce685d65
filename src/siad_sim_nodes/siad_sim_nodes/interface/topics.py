"""Topic names, message types and QoS of the siad-sim node graph (one place for all nodes).

Truth and sensed data live on separate topics; the deploy logic subscribes to
sensed air data only. Every message type of this project starts with a
builtin_interfaces/Time `stamp` (sim time), as /clock's Clock does.
"""

CLOCK = "/clock"
TRAJECTORY = "/trajectory/state"
AERO = "/aero/coefficients"
PITCH = "/attitude/pitch"
AIR_DATA = "/sensors/air_data"
DEPLOY_COMMAND = "/deploy/command"
DEPLOY_STATUS = "/deploy/status"
VEHICLE_EVENTS = "/vehicle/events"
STEP_ACK = "/lockstep/ack"
RECORDER_STATUS = "/recorder/status"
RUN_RESET = "/siad/run"

TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    TRAJECTORY: "siad_msgs/msg/TrajectoryState",
    AERO: "siad_msgs/msg/AeroCoefficients",
    PITCH: "siad_msgs/msg/PitchState",
    AIR_DATA: "siad_msgs/msg/AirData",
    DEPLOY_COMMAND: "siad_msgs/msg/DeployCommand",
    DEPLOY_STATUS: "siad_msgs/msg/DeployLogicStatus",
    VEHICLE_EVENTS: "siad_msgs/msg/VehicleEvent",
    STEP_ACK: "siad_msgs/msg/StepAck",
}
"""Every topic of a run, all recorded (RECORDER_STATUS, the recorder's own, and RUN_RESET, the
supervisor's reset of a graph between runs, are control topics and are not)."""

FSW_TOPICS = (DEPLOY_COMMAND, DEPLOY_STATUS)
"""Published by the flight software under test, which may be a team's node (any durability)."""

LATCHED_TOPICS = (DEPLOY_COMMAND, VEHICLE_EVENTS)
"""Reliable + transient local, so that late joiners (and replays) see every command and event."""

QUEUE_DEPTH = 1000
"""History depth of every reliable publisher and subscription: deep enough that a subscriber
that falls behind by up to 10 s of sim time at 100 Hz loses nothing."""
