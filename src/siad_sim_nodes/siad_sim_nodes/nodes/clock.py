"""Clock node: the single owner of sim time, publishing /clock in lockstep.

It starts sim time once every participant is READY and its own /clock
publisher is matched, then publishes step k only after every participant has
acknowledged what it owes (see siad_sim_nodes.ros_support). If a participant
owes an acknowledgement for longer than `ack_timeout_s` of wall time, the run
stops: the clock publishes RUN_END naming the node(s) and exits with status 3.
"""

from __future__ import annotations

import sys
import time

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import StepAck, VehicleEvent

from ..interface import topics
from .lockstep import ACK_TOPICS, READY_STEP, LockstepNode, ack_from_cdr, declare, finite, run_nodes, to_stamp

EXIT_TIMEOUT = 3


class ClockNode(LockstepNode):
    """Publishes /clock step by step; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__("siad_clock", **kwargs)
        self.participants = declare(
            self,
            "participants",
            ["siad_trajectory"],
            lambda v: len(v) > 0 and all(v),
            "a non-empty list of node names",
        )
        self.ack_timeout_s = declare(
            self, "ack_timeout_s", 2.0, finite(0.05, 600.0), "a wall time in [0.05, 600] s"
        )
        self.start_timeout_s = declare(
            self, "start_timeout_s", 60.0, finite(1.0, 3600.0), "a wall time in [1, 3600] s"
        )
        self.max_steps = declare(
            self, "max_steps", 10_000_000, lambda v: isinstance(v, int) and v > 0, "an integer > 0"
        )
        self.clock_pub = self.make_publisher(ClockMsg, topics.CLOCK)
        self.event_pub = self.make_publisher(VehicleEvent, topics.VEHICLE_EVENTS)
        self.subscribe(StepAck, topics.STEP_ACK, self.on_ack)
        for topic, (node, _has_next) in ACK_TOPICS.items():
            if node in self.participants:
                self.subscribe(None, topic, self._data_ack(node, topic), raw=True)
        self.ready = set()
        self.due = {name: 0 for name in self.participants}
        self.pending: dict[str, dict[int, int]] = {name: {} for name in self.participants}
        self.step = -1
        self.started = False
        self.finished = False
        self.exit_status = 0
        self.fault_detail = None
        self.end_requested = False
        self.created = time.monotonic()
        self.wait_since = time.monotonic()
        self.run_started_wall = None
        self.run_wall = 0.0
        self.create_timer(0.1, self.guarded(self.watchdog), clock=self._steady)

    def _data_ack(self, node: str, topic: str):
        def on_data(data: bytes):
            step, next_step = ack_from_cdr(topic, data)
            self.pending[node][step] = next_step
            self.try_advance()

        return on_data

    def on_ack(self, msg: StepAck):
        name = msg.node
        if name not in self.due:
            return
        if msg.step == READY_STEP:
            self.ready.add(name)
            self.try_start()
            return
        self.pending[name][msg.step] = msg.next_step
        self.try_advance()

    def try_start(self):
        if self.started or self.ready != set(self.participants):
            return
        if self.clock_pub.get_subscription_count() < self.expected_subscribers.get(topics.CLOCK, 0):
            return
        self.started = True
        self.run_started_wall = time.perf_counter()
        self.publish_step(0)

    def publish_step(self, step: int):
        self.step = step
        self.wait_since = time.monotonic()
        self.send(topics.CLOCK, ClockMsg(clock=to_stamp(step * self.dt)))

    def owed(self):
        """Participants the clock still waits for at the current step."""
        missing = []
        for name in self.participants:
            pending = self.pending[name]
            while self.due[name] <= self.step and self.due[name] in pending:
                next_step = pending.pop(self.due[name])
                if next_step == 0:
                    self.end_requested = True
                    next_step = 2**63
                self.due[name] = next_step
            if self.due[name] <= self.step:
                missing.append(name)
        return missing

    def try_advance(self):
        if not self.started or self.finished or self.owed():
            return
        if self.end_requested or self.step + 1 >= self.max_steps:
            self.finish(0)
            return
        self.publish_step(self.step + 1)

    def finish(self, status: int):
        self.finished = True
        self.exit_status = status
        if self.done_future is not None and not self.done_future.done():
            self.done_future.set_result(status)
        if self.run_started_wall is not None:
            self.run_wall = time.perf_counter() - self.run_started_wall

    def watchdog(self, *_):
        if self.finished:
            return
        now = time.monotonic()
        if not self.started:
            self.try_start()
            if not self.started and now - self.created > self.start_timeout_s:
                missing = sorted(set(self.participants) - self.ready) or ["/clock subscribers"]
                self.fault(
                    f"graph not connected after {self.start_timeout_s:g} s: waiting for {', '.join(missing)}"
                )
            return
        missing = self.owed()
        if missing and now - self.wait_since > self.ack_timeout_s:
            self.fault(
                f"{', '.join(missing)} did not acknowledge step {self.step} within {self.ack_timeout_s:g} s"
            )

    def fault(self, detail: str):
        self.fault_detail = detail
        self.get_logger().error(detail)
        sys.stderr.write(f"siad_clock: {detail}\n")
        event = VehicleEvent(
            stamp=to_stamp(max(self.step, 0) * self.dt),
            step=max(self.step, 0),
            event=VehicleEvent.RUN_END,
            detail=f"fault: {detail}",
            sim_time=max(self.step, 0) * self.dt,
            true_mach=float("nan"),
            sensed_mach=float("nan"),
            alpha=float("nan"),
        )
        self.send(topics.VEHICLE_EVENTS, event)
        self.finish(EXIT_TIMEOUT)

    def extra_stats(self):
        return {
            "last_step": self.step,
            "run_wall_s": self.run_wall,
            "exit_status": self.exit_status,
            "finished": self.finished,
            "fault": self.fault_detail,
        }


def main(args=None):
    holder = {}

    def make():
        holder["clock"] = ClockNode()
        return holder["clock"]

    status = run_nodes([make], args=args)
    if status == 0 and "clock" in holder:
        status = holder["clock"].exit_status
    sys.exit(status)


if __name__ == "__main__":
    main()
