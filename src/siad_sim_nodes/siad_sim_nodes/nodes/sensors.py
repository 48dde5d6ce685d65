"""Sensors node: sensed Mach and alpha from truth, through the seeded sensor model.

Thin adapter around siad_sim_nodes.core.sensors.AirDataSensor. At every step
it feeds the model the truth of that step (trajectory and pitch topics) and
publishes an AirData message at step 0 and at every scheduled delivery step. A scheduled
delivery that the model drops (dropout of every channel) is still published,
with both validity flags false and NaN values: in lockstep the deploy logic
must know that the slot has passed; its adapter treats such a message as no
delivery. Every message carries next_step, the next scheduled delivery: the clock waits
for this node only at deliveries, so the steps between need no acknowledgement.
"""

from __future__ import annotations

import math

from siad_msgs.msg import AirData, PitchState, TrajectoryState

from ..core.sensors import CHANNELS, AirDataSensor, SensorConfig
from ..errors import ConfigurationError
from ..interface import topics
from .lockstep import LockstepNode, ParameterError, run_nodes, to_stamp


def sensor_config(node: LockstepNode) -> SensorConfig:
    """The sensor model of the node's (schema-declared) parameters."""
    p = node.parameters
    values = {name: value for name, value in p.items() if name.split(".")[0] in CHANNELS}
    try:
        return SensorConfig.from_parameters(
            {**values, "faults": p["faults"], "seed": p["seed"], "dt": node.dt}
        )
    except ConfigurationError as exc:
        raise ParameterError(f"node {node.get_name()}: {exc}") from None


def delivery_schedule(config: SensorConfig):
    """(period, latency) in steps of each channel."""
    return [getattr(config, c).validate(f"sensors.{c}", config.dt) for c in CHANNELS]


def next_delivery(step: int, schedule) -> int:
    """First scheduled delivery step after `step` (any channel)."""
    best = None
    for period, latency in schedule:
        k = max(step + 1, latency)
        k += (-k) % period
        best = k if best is None else min(best, k)
    return best


class SensorsNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_sensors", **kwargs)
        self.config = sensor_config(self)
        self.sensor = AirDataSensor(self.config)
        self.schedule = delivery_schedule(self.config)
        self.pub = self.make_publisher(AirData, topics.AIR_DATA)
        self.trajectory = {}
        self.pitch = {}
        self.subscribe_by_step(TrajectoryState, topics.TRAJECTORY, self.trajectory)
        self.subscribe_by_step(PitchState, topics.PITCH, self.pitch)
        self.next_step = 0

    def process(self):
        while self.next_step in self.trajectory and self.next_step in self.pitch:
            k = self.next_step
            traj, pitch = self.trajectory.pop(k), self.pitch.pop(k)
            t = k * self.dt
            sample = self.sensor.sample(k, t, traj.mach, pitch.alpha)
            # Step 0 is always published so that subscribers learn the schedule from next_step.
            scheduled = k == 0 or next_delivery(k - 1, self.schedule) == k
            if sample is not None or scheduled:
                nan = math.nan
                msg = AirData(
                    stamp=to_stamp(t),
                    step=k,
                    next_step=next_delivery(k, self.schedule),
                    mach=sample.mach if sample else nan,
                    mach_valid=bool(sample and sample.mach_valid),
                    alpha=sample.alpha if sample else nan,
                    alpha_valid=bool(sample and sample.alpha_valid),
                    alpha_deg=sample.alpha_deg if sample else nan,
                    sample_time=sample.sample_time if sample else t,
                )
                self.send(topics.AIR_DATA, msg)  # acknowledges step k (ACK_TOPICS)
            # between deliveries the node owes the clock nothing (next_step of its last AirData)
            self.steps_done += 1
            self.next_step = k + 1


def main(args=None):
    import sys

    sys.exit(run_nodes([SensorsNode], args=args))


if __name__ == "__main__":
    main()
