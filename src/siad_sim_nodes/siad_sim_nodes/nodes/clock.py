"""Clock node: the single owner of sim time, publishing /clock in lockstep.

It starts sim time once every participant (and every start gate: the supervisor, when it
checks an external flight software first) is READY and its own /clock publisher is matched,
then publishes step k only after every participant has acknowledged what it owes (see
nodes/lockstep.py). If a participant owes an acknowledgement for longer than `ack_timeout_s`
of wall time, the run stops: the clock publishes RUN_END naming the node(s) and exits with
status 3.

A graph that flies several runs (`campaign --graph`) builds the clock anew for every run, but a
team's external flight software and the supervisor's start gate outlive a run: their StepAck
writers are transient local, so an old READY of theirs would reach the new clock at once.
`persistent_nodes` names them, and their READY counts only if its next_step equals
`ready_sequence` (RunReset.sequence: the runs the graph flew before; 0 for a fresh graph, so
a node that never heard of resets is READY as always on a fresh graph); their StepAcks before
that READY are an earlier run's and are ignored.

The flight software's /deploy/status messages are its acknowledgements: `fsw_node` names the
node they come from (siad_deploy_logic, or a team's external node). A status whose next_step
is not after its step breaks the contract and stops the run.

Paced mode (`realtime_factor`, `siad-sim run --realtime`): step k is published no earlier
than t0 + k dt / factor of wall time (t0: step 0), and still only after the participants'
acknowledgements; the lateness of every step against that schedule is kept for the summary.
"""

from __future__ import annotations

import sys
import time

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import StepAck, VehicleEvent

from ..interface import topics
from .lockstep import ACK_TOPICS, READY_STEP, LockstepNode, ack_from_cdr, run_nodes, to_stamp
from .parameters import declare_plumbing

EXIT_TIMEOUT = 3


class ClockNode(LockstepNode):
    """Publishes /clock step by step; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__("siad_clock", **kwargs)
        self.participants = declare_plumbing(
            self,
            "participants",
            ["siad_trajectory"],
            "a non-empty list of node names",
            lambda v: len(v) > 0 and all(v),
        )
        self.max_steps = declare_plumbing(
            self, "max_steps", 10_000_000, "an integer > 0", lambda v: isinstance(v, int) and v > 0
        )
        self.fsw_node = declare_plumbing(self, "fsw_node", "siad_deploy_logic", "a ROS node name")
        self.start_gates = [g for g in declare_plumbing(self, "start_gates", [""], "node names") if g]
        self.persistent_nodes = {
            n for n in declare_plumbing(self, "persistent_nodes", [""], "node names") if n
        }
        self.ready_sequence = declare_plumbing(
            self, "ready_sequence", 0, "an integer >= 0", lambda v: isinstance(v, int) and v >= 0
        )
        self.ack_timeout_s = self.parameters["ack_timeout_s"]
        self.start_timeout_s = self.parameters["start_timeout_s"]
        self.realtime_factor = self.parameters["realtime_factor"]
        self.clock_pub = self.make_publisher(ClockMsg, topics.CLOCK)
        self.event_pub = self.make_publisher(VehicleEvent, topics.VEHICLE_EVENTS)
        self.subscribe(StepAck, topics.STEP_ACK, self.on_ack)
        for topic, (node, _has_next) in ACK_TOPICS.items():
            if topic == topics.DEPLOY_STATUS:
                node = self.fsw_node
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
        self.step0_monotonic: float | None = None
        self.run_wall = 0.0
        self.lateness: list[float] = []  # paced mode: wall s each step came after its schedule
        self._pace_timer = None
        self._paced: tuple[int, float] | None = None  # (step, wall time it is due)
        self.create_timer(0.1, self.guarded(self.watchdog), clock=self._steady)

    def _data_ack(self, node: str, topic: str):
        def on_data(data: bytes):
            step, next_step = ack_from_cdr(topic, data)
            if node == self.fsw_node and next_step <= step and not self.finished:
                self.fault(
                    f"flight software {node} broke the contract: its status of step {step} "
                    f"announces next_step {next_step}; accepted is a step after {step}"
                )
                return
            self.pending[node][step] = next_step
            self.try_advance()

        return on_data

    def on_ack(self, msg: StepAck):
        name = msg.node
        if name in self.persistent_nodes:
            if msg.step == READY_STEP and msg.next_step != self.ready_sequence:
                return  # a READY of an earlier run of this graph
            if msg.step != READY_STEP and name not in self.ready:
                return  # an acknowledgement of an earlier run
        if name in self.start_gates and msg.step == READY_STEP:
            self.ready.add(name)
            self.try_start()
            return
        if name not in self.due:
            return
        if msg.step == READY_STEP:
            self.ready.add(name)
            self.try_start()
            return
        self.pending[name][msg.step] = msg.next_step
        self.try_advance()

    def try_start(self):
        if self.started or self.ready != set(self.participants) | set(self.start_gates):
            return
        if self.clock_pub.get_subscription_count() < self.expected_subscribers.get(topics.CLOCK, 0):
            return
        self.started = True
        self.step0_monotonic = time.monotonic()  # the orchestrator's start-up timing uses it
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
        if self.realtime_factor is not None:
            self.pace(self.step + 1)
            return
        self.publish_step(self.step + 1)

    def pace(self, step: int) -> None:
        """Publish STEP at its wall-clock time (paced mode), or now if that has passed.

        One periodic 1 ms timer publishes a step that is not due yet (a timer created and
        destroyed per step stops firing after a few hundred with rclpy 9.1.2's EventsExecutor)."""
        due = self.run_started_wall + step * self.dt / self.realtime_factor
        if time.perf_counter() >= due:
            self.lateness.append(time.perf_counter() - due)
            self.publish_step(step)
            return
        self._paced = (step, due)
        if self._pace_timer is None:
            self._pace_timer = self.create_timer(0.001, self.guarded(self._pace_tick), clock=self._steady)

    def _pace_tick(self, *_) -> None:
        if self._paced is None or self.finished:
            return
        step, due = self._paced
        now = time.perf_counter()
        if now >= due:
            self._paced = None
            self.lateness.append(now - due)
            self.publish_step(step)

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
                missing = sorted((set(self.participants) | set(self.start_gates)) - self.ready)
                missing = missing or ["/clock subscribers"]
                unreset = [n for n in missing if n in self.persistent_nodes and self.ready_sequence > 0]
                if unreset:
                    self.fault(
                        f"{', '.join(unreset)} did not reset: no READY with next_step={self.ready_sequence} "
                        f"within {self.start_timeout_s:g} s of the reset (a node that outlives a run "
                        "answers /siad/run with READY next_step=RunReset.sequence; docs/fsw_interface.md)"
                    )
                    return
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
        step = max(self.step, 0)
        self.send_event(step, VehicleEvent.RUN_END, f"fault: {detail}", step * self.dt, float("nan"))
        self.finish(EXIT_TIMEOUT)

    def extra_stats(self):
        return {
            "last_step": self.step,
            "run_wall_s": self.run_wall,
            "exit_status": self.exit_status,
            "finished": self.finished,
            "fault": self.fault_detail,
            "realtime_factor": self.realtime_factor,
            "lateness_s": pacing(self.lateness),
            "step0_monotonic": self.step0_monotonic,
        }


def pacing(lateness: list[float]) -> dict | None:
    """Median and worst lateness of the paced steps, s (None in lockstep mode)."""
    if not lateness:
        return None
    ordered = sorted(lateness)
    return {"steps": len(ordered), "median": ordered[len(ordered) // 2], "worst": ordered[-1]}


def main(args=None):
    holder = {}

    def make(**kwargs):
        holder["clock"] = ClockNode(**kwargs)
        return holder["clock"]

    status = run_nodes([make], args=args)
    if status == 0 and "clock" in holder:
        status = holder["clock"].exit_status
    sys.exit(status)


if __name__ == "__main__":
    main()
