"""Sensor-replay node: a recording's sensed air data, fed back in lockstep (open loop).

Stands in for the sensors node (same name, siad_sensors) when `siad-sim run
--replay-sensors BAG` tests a deploy logic against a recorded sensor stream:
at each /clock step it publishes, byte for byte, the AirData recorded at that
step (which acknowledges the step, as the sensors node's deliveries do) or a
StepAck. After the last recorded step it asks the clock to end the run.
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import AirData

from ..errors import ConfigurationError
from ..interface import layouts, topics
from .lockstep import LockstepNode, ParameterError, from_stamp, run_nodes, step_of
from .parameters import declare_plumbing

_AIR_DATA_STEP = layouts.AIR_DATA.reader("step")
_CLOCK_STAMP = layouts.CLOCK.reader("clock.sec", "clock.nanosec")


def recorded_air_data(bag_path):
    """({step: AirData CDR bytes}, last recorded /clock time in ns) of a recording."""
    from ..recording import open_bag

    bag = open_bag(bag_path, verify=True)
    samples, last = {}, 0
    for message, values in bag.fields({topics.AIR_DATA: _AIR_DATA_STEP, topics.CLOCK: _CLOCK_STAMP}):
        if message.topic == topics.AIR_DATA:
            samples[values[0]] = bytes(message.data)
        else:
            sec, nanosec = values
            last = max(last, sec * 1_000_000_000 + nanosec)
    return samples, last


class SensorReplayNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_sensors", **kwargs)
        bag = declare_plumbing(self, "bag", "", "the path of a recording", lambda v: bool(v))
        try:
            self.samples, last_ns = recorded_air_data(bag)
        except ConfigurationError as exc:
            raise ParameterError(f"node siad_sensors (replay): {exc}") from None
        self.last_step = step_of(last_ns * 1e-9, self.dt)
        self.pub = self.make_publisher(AirData, topics.AIR_DATA)
        self.subscribe(ClockMsg, topics.CLOCK, self.on_clock)

    def on_clock(self, msg):
        k = step_of(from_stamp(msg.clock), self.dt)
        data = self.samples.get(k)
        if k >= self.last_step:
            if data is not None:
                self._topic_publishers[topics.AIR_DATA].publish(data)
                self.published[topics.AIR_DATA] += 1
            self.ack(k, 0)  # the recording ends here: end the run
            return
        if data is not None:
            self._topic_publishers[topics.AIR_DATA].publish(data)  # acknowledges step k
            self.published[topics.AIR_DATA] += 1
        else:
            self.ack(k, k + 1)


def main(args=None):
    import sys

    sys.exit(run_nodes([SensorReplayNode], args=args))


if __name__ == "__main__":
    main()
