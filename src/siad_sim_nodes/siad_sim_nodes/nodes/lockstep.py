"""Shared ROS 2 plumbing of the siad-sim nodes: QoS, stamps, validated parameters, lockstep.

Lockstep protocol (the clock node owns sim time):
- The clock node publishes /clock for step k (t_k = k dt) only after every
  participant has acknowledged the steps it owes. A participant acknowledges
  step k with StepAck(step=k, next_step=n): it has published its outputs of step
  k and consumed its inputs, and the clock must next wait for it at step n
  (n = k+1 for physics nodes, the next tick for slower nodes). next_step = 0
  with step > 0 asks the clock to end the run after step k.
- To save messages, a data message can stand for the acknowledgement: the
  clock reads (step, next_step) from the leading fields of the pitch state
  (attitude), the aero coefficients (aero), the air data (sensors, on its
  delivery steps) and the deploy-logic status (deploy logic, on its ticks);
  see ACK_TOPICS; the trajectory's state of step k acknowledges k (its next_step is 0
  when the run ends after k). Between deliveries the sensors node owes nothing (its
  AirData's next_step is the next delivery), so no data step needs a StepAck: StepAck
  carries READY only (and the acknowledgements of a team's node that wants them).
- Each node also waits, before processing a step, until the inputs of that step
  have arrived (DDS orders samples per writer only, not across writers), so the
  message sequence is the same in every run and in every process layout.
- Before sim time starts, every node announces READY (StepAck with
  step = READY_STEP) once each of its publishers has matched the number of
  subscribers the orchestrator expects on that topic; the clock starts after
  every participant is READY and its own /clock publisher is matched.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections import Counter

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from siad_msgs.msg import StepAck, VehicleEvent

from ..errors import ParameterError
from ..interface import layouts, topics
from ..interface.messages import message_class
from .parameters import declare_plumbing, declare_schema_parameters


def _process_started() -> float:
    """time.monotonic() at which this process started (from /proc: clock ticks since boot)."""
    try:
        with open("/proc/self/stat") as handle:
            ticks = int(handle.read().rsplit(")", 1)[1].split()[19])
        return ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return math.nan


PROCESS_STARTED = _process_started()
TRACE_DIR = os.environ.get("SIAD_SIM_TRACE")  # a folder: record every callback and publish (bench)
IMPORTED = time.monotonic()  # when the lockstep base (and with it rclpy) was imported

READY_STEP = 2**64 - 1
"""StepAck.step value meaning: this node is connected and ready for step 0."""

ACK_TOPICS = {
    # topic: (node whose message acknowledges, has a next_step field)
    topics.TRAJECTORY: ("siad_trajectory", True),
    topics.AERO: ("siad_aero", False),
    topics.PITCH: ("siad_attitude", False),
    topics.AIR_DATA: ("siad_sensors", True),
    topics.DEPLOY_STATUS: ("siad_deploy_logic", True),
}
_ACK_READERS = {
    topic: layouts.LAYOUTS[topics.TYPES[topic]].reader(*(("step", "next_step") if has_next else ("step",)))
    for topic, (_node, has_next) in ACK_TOPICS.items()
}


def ack_from_cdr(topic: str, data: bytes) -> tuple[int, int]:
    """(step, next_step) of a message on an ACK_TOPICS topic, read from its CDR bytes.

    The fields are read at the offsets of interface.layouts; a type without a next_step field
    acknowledges one step (next_step = step + 1). ValueError if DATA is too short.
    """
    values = _ACK_READERS[topic].read(data)
    return (values[0], values[1]) if len(values) == 2 else (values[0], values[0] + 1)


class NodeFault(RuntimeError):
    """An exception inside a node's callback, tagged with the node's name."""

    def __init__(self, node_name: str, error: BaseException):
        super().__init__(f"{type(error).__name__}: {error}")
        self.node_name = node_name


def qos_for(topic: str, subscriber: bool = False) -> QoSProfile:
    """Reliable, deep, transient-local QoS for every topic.

    Transient local, because a subscription matched late gets what was published before it:
    in a graph that flies several runs (graph.orchestrator.GraphSession) a new node's
    publisher can count a subscription of the run before, destroyed but not yet forgotten by
    discovery, and start before the new one is matched. A volatile subscription (a team's,
    an outside listener's) still matches these publishers and gets live samples only.

    subscriber=True: the QoS a subscription uses. On the topics a team's flight software
    publishes (/deploy/command, /deploy/status) it is VOLATILE, which matches a publisher of
    either durability (docs/fsw_interface.md); a TRANSIENT_LOCAL subscription would silently
    never match a VOLATILE publisher. (A team's node outlives the runs of a graph, so its
    history is never wanted: its reset is the READY handshake of nodes/clock.py.)"""
    durability = DurabilityPolicy.TRANSIENT_LOCAL
    if subscriber and topic in topics.FSW_TOPICS:
        durability = DurabilityPolicy.VOLATILE
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=topics.QUEUE_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=durability,
    )


def to_stamp(seconds: float) -> TimeMsg:
    """builtin_interfaces/Time of a sim time in s (nanosecond resolution)."""
    nanoseconds = int(round(seconds * 1e9))
    return TimeMsg(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def from_stamp(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def step_of(seconds: float, dt: float) -> int:
    return int(round(seconds / dt))


def declare(node: Node, name: str, default, check=None, accepted: str = ""):
    """Declare a node-local parameter that has no schema entry (e.g. the Rerun bridge's) and
    validate it; ParameterError names it and what is accepted."""
    value = node.declare_parameter(name, default).value
    if check is not None and not check(value):
        raise ParameterError(f"node {node.get_name()}: parameter {name}={value!r}: accepted is {accepted}")
    return value


def finite(low=-math.inf, high=math.inf):
    return lambda v: isinstance(v, (int, float)) and math.isfinite(v) and low <= v <= high


class LockstepNode(Node):
    """A node that takes part in the lockstep barrier (see the module docstring)."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self.parameters = declare_schema_parameters(self)
        self.rate_hz = self.parameters["rate_hz"]
        self.dt = 1.0 / self.rate_hz
        expected = declare_plumbing(
            self,
            "expected_subscribers",
            [""],
            "entries 'topic=count'",
            lambda v: all(_expected_entry_ok(e) for e in v if e),
        )
        self.expected_subscribers = dict(_parse_expected(e) for e in expected if e)
        self.stats_file = declare_plumbing(self, "stats_file", "", "a file path, or '' for none")
        self.startup = {"created": time.monotonic()}  # monotonic s: when it was created, READY
        self.published: Counter = Counter()
        self.busy_seconds = 0.0
        self.steps_done = 0
        self._topic_publishers: dict[str, object] = {}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ack_pub = self.create_publisher(StepAck, topics.STEP_ACK, qos_for(topics.STEP_ACK))
        self.done_future = None  # set by run_nodes; a node completes it to end its process
        # (kind, label, start ns, end ns) of every callback and publish, when tracing
        self.trace: list[tuple[str, str, int, int]] | None = [] if TRACE_DIR else None
        self._ready_sent = False
        self._ready_timer = self.create_timer(0.02, self._check_ready, clock=self._steady)

    def guarded(self, callback, label: str | None = None):
        """Wrap a callback so that an exception in it is reported with this node's name.
        label: what the trace calls it (default: the callback's name)."""
        name = self.get_name()
        label = label or getattr(callback, "__qualname__", "callback")

        def wrapper(*args):
            try:
                with BusyTimer(self, label):
                    return callback(*args)
            except NodeFault:
                raise
            except Exception as exc:
                raise NodeFault(name, exc) from exc

        return wrapper

    def subscribe_by_step(self, msg_type, topic: str, store: dict):
        """Keep every message of TOPIC in STORE by its step and call self.process()."""

        def keep(msg):
            store[msg.step] = msg
            self.process()

        return self.subscribe(msg_type, topic, keep)

    def process(self):
        """Process whatever steps the buffered inputs make ready (nodes that buffer override it)."""

    def subscribe(self, msg_type, topic: str, callback, raw: bool = False):
        """Subscribe with the topic's QoS; raw=True hands the callback the CDR bytes."""
        if msg_type is None:
            msg_type = message_class(topics.TYPES[topic])
        return self.create_subscription(
            msg_type, topic, self.guarded(callback, topic), qos_for(topic, subscriber=True), raw=raw
        )

    # publishing with counts --------------------------------------------------------------------
    def make_publisher(self, msg_type, topic: str):
        pub = self.create_publisher(msg_type, topic, qos_for(topic))
        self._topic_publishers[topic] = pub
        return pub

    def send(self, topic: str, msg) -> None:
        if self.trace is None:
            self._topic_publishers[topic].publish(msg)
        else:
            start = time.perf_counter_ns()
            self._topic_publishers[topic].publish(msg)
            self.trace.append(("publish", topic, start, time.perf_counter_ns()))
        self.published[topic] += 1

    def send_event(
        self,
        k: int,
        kind: int,
        detail: str,
        sim_time: float,
        true_mach: float,
        alpha: float = math.nan,
        sensed_mach: float = math.nan,
    ) -> None:
        """A VehicleEvent of step K on /vehicle/events, stamped at SIM_TIME (s; alpha in rad)."""
        self.send(
            topics.VEHICLE_EVENTS,
            VehicleEvent(
                stamp=to_stamp(sim_time),
                step=k,
                event=kind,
                detail=detail,
                sim_time=sim_time,
                true_mach=true_mach,
                sensed_mach=sensed_mach,
                alpha=alpha,
            ),
        )

    def ack(self, step: int, next_step: int) -> None:
        msg = StepAck(stamp=to_stamp(step * self.dt), step=step, next_step=next_step, node=self.get_name())
        if self.trace is None:
            self._ack_pub.publish(msg)
        else:
            start = time.perf_counter_ns()
            self._ack_pub.publish(msg)
            self.trace.append(("publish", topics.STEP_ACK, start, time.perf_counter_ns()))
        self.published[topics.STEP_ACK] += 1
        self.steps_done += 1

    # readiness --------------------------------------------------------------------------------
    def _check_ready(self, *_):
        if self._ready_sent:
            return
        publishers = {**self._topic_publishers, topics.STEP_ACK: self._ack_pub}
        waiting = False
        for topic, count in self.expected_subscribers.items():
            pub = publishers.get(topic)
            if pub is None:
                continue
            if pub.get_subscription_count() < count:
                waiting = True
            elif f"matched {topic}" not in self.startup:  # when each publisher was matched
                self.startup[f"matched {topic}"] = time.monotonic()
        if waiting:
            return
        self._ready_sent = True
        self.startup["ready"] = time.monotonic()
        self._ready_timer.cancel()
        self._ack_pub.publish(StepAck(step=READY_STEP, next_step=0, node=self.get_name()))
        self.published[topics.STEP_ACK] += 1

    # statistics -------------------------------------------------------------------------------
    def write_stats(self) -> None:
        if not self.stats_file:
            return
        stats = {
            "node": self.get_name(),
            "pid": os.getpid(),
            "published": dict(self.published),
            "busy_seconds": self.busy_seconds,
            "steps": self.steps_done,
            "startup": {"process": PROCESS_STARTED, "imported": IMPORTED, **self.startup},
        }
        stats.update(self.extra_stats())
        if self.trace is not None and TRACE_DIR:
            os.makedirs(TRACE_DIR, exist_ok=True)
            with open(os.path.join(TRACE_DIR, f"{self.get_name()}.json"), "w") as handle:
                json.dump(self.trace, handle)
        os.makedirs(os.path.dirname(self.stats_file) or ".", exist_ok=True)
        tmp = self.stats_file + ".tmp"
        with open(tmp, "w") as handle:
            json.dump(stats, handle)
        os.replace(tmp, self.stats_file)

    def extra_stats(self) -> dict:
        return {}


class BusyTimer:
    """Context manager adding the wall time spent inside to node.busy_seconds (and, when the
    node traces, the callback's span to node.trace)."""

    __slots__ = ("node", "label", "start")

    def __init__(self, node, label: str = "callback"):
        self.node = node
        self.label = label

    def __enter__(self):
        self.start = time.perf_counter_ns()

    def __exit__(self, *exc):
        end = time.perf_counter_ns()
        self.node.busy_seconds += (end - self.start) * 1e-9
        if self.node.trace is not None:
            self.node.trace.append(("callback", self.label, self.start, end))


def _parse_expected(entry: str):
    topic, _, count = entry.partition("=")
    return topic.strip(), int(count)


def _expected_entry_ok(entry: str) -> bool:
    topic, sep, count = entry.partition("=")
    return bool(sep) and topic.startswith("/") and count.strip().isdigit()


PHASE_STATS = "SIGUSR1"
"""The orchestrator's shutdown phase 1: write the stats (published counts), keep serving."""
PHASE_EXIT = "SIGUSR2"
"""The orchestrator's phase 2: exit now (the recorder holds every published message)."""
SIGNAL_LATENCY_S = 0.05
"""Longest wall time the executor's C++ loop runs before Python's signal handlers get a turn:
how late a node process can answer the orchestrator's signals (a graph's reset waits for it)."""
RESET = "SIGHUP"
"""The orchestrator's reset between the runs of one graph: build the nodes anew for the run
that the control file (CONTROL_ENV) names."""
CONTROL_ENV = "SIAD_SIM_CONTROL"
"""Environment variable: the JSON control file of a graph that flies several runs, written by
graph.orchestrator.GraphSession: {"sequence": runs the graph flew before this one,
"params_file": the next run's ros__parameters YAML ('' : destroy the nodes, the graph parks),
"output_dir": the recorder's next bag ('' : record nothing; nodes/recorder.py)}."""


def read_control() -> dict:
    """The orchestrator's control file (CONTROL_ENV); RuntimeError if it is missing or bad."""
    path = os.environ.get(CONTROL_ENV)
    if not path:
        raise RuntimeError(f"reset requested, but {CONTROL_ENV} names no control file")
    try:
        with open(path) as handle:
            control = json.load(handle)
        return {"sequence": int(control["sequence"]), "params_file": str(control["params_file"])}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RuntimeError(f"reset requested, but control file {path} is unreadable ({exc})") from None


def run_nodes(node_factories, args=None) -> int:
    """Create the nodes, spin them on one EventsExecutor, write their stats, exit on request.

    The EventsExecutor cuts the per-message dispatch cost by an order of
    magnitude against the SingleThreadedExecutor (measured: ~25 us against
    ~550 us per in-process hop on this machine), which is what makes lockstep
    at 100 Hz run many times faster than real time.

    Reset (SIGHUP, from the orchestrator of a graph that flies several runs, after the run
    ended and the recorder holds everything; read_control says what to do): with no params
    file, every node is destroyed (the graph is parked: this process hosts no node until the
    next run); with the params file of a new sequence, the nodes are built anew by their
    factories, with that file as their own --params-file and no global arguments, so a reset
    node is the node a fresh process would build -- same parameters, same state, same
    messages -- without the process start and DDS participant discovery of a fresh graph.
    NODE_FACTORIES take keyword arguments for rclpy.node.Node.

    Shutdown is two-phase, so that no reliable sample dies with its writer before
    the recorder has it: SIGUSR1 (from the orchestrator) writes every node's stats
    (published counts) and keeps spinning, serving retransmissions; SIGUSR2 ends the
    process. The orchestrator sends SIGUSR2 once the recorder holds every published
    message. SIGINT or SIGTERM -- from anyone else: a user, a test, a supervisor --
    writes the stats and ends the process at once, with status 128 + the signal, so
    that the orchestrator reports which process was stopped. A node fault (exception
    in a callback) writes the stats and ends the process at once. Exit status: 0 on
    the orchestrator's shutdown, 2 on a parameter error, 1 on a node fault, 130/143 on
    SIGINT/SIGTERM.
    """
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    requests: list[int] = []
    resets: list[int] = []
    for name in ("SIGINT", "SIGTERM", PHASE_STATS, PHASE_EXIT):
        signal.signal(getattr(signal, name), lambda number, frame: requests.append(number))
    signal.signal(getattr(signal, RESET), lambda number, frame: resets.append(number))
    stop_now = {signal.SIGINT, signal.SIGTERM, getattr(signal, PHASE_EXIT)}
    nodes = []
    status = 0
    stats_written = False

    def write_all_stats():
        for node in nodes:
            try:
                node.write_stats()
            except Exception as exc:
                sys.stderr.write(f"{node.get_name()}: cannot write stats: {exc}\n")

    sequence = 0

    def build(executor, **node_kwargs):
        done = Future()
        for factory in node_factories:
            node = factory(**node_kwargs)
            nodes.append(node)
            node.done_future = done
            executor.add_node(node)
        return done

    try:
        executor = EventsExecutor()
        done = build(executor)
        # spin_until_future_complete stays in the executor's C++ loop between callbacks
        # (a Python spin_once loop cost ~30 us per callback more, measured in a profile);
        # the timeout returns to Python for signals. Without a timeout, the EventsExecutor
        # of rclpy 9.1.2 dispatches nothing. Once `done` is complete (the clock finished),
        # spin_until_future_complete returns at once: spin_once then, or the loop spins hot.
        while rclpy.ok() and not stop_now & set(requests):
            if resets:
                resets.clear()
                control = read_control()
                rebuild = bool(control["params_file"]) and control["sequence"] > sequence
                if rebuild or not control["params_file"]:
                    if nodes:  # the final counts: nothing is published after this
                        write_all_stats()
                    for node in nodes:
                        executor.remove_node(node)
                        node.destroy_node()
                    nodes.clear()
                    requests.clear()  # phase 1 of the run before was for the run before
                    stats_written = False
                if rebuild:
                    sequence = control["sequence"]
                    done = build(
                        executor,
                        cli_args=["--ros-args", "--params-file", control["params_file"]],
                        use_global_arguments=False,
                    )
            if requests and not stats_written:
                write_all_stats()
                stats_written = True
            if done.done():
                executor.spin_once(timeout_sec=SIGNAL_LATENCY_S)
            else:
                executor.spin_until_future_complete(done, timeout_sec=SIGNAL_LATENCY_S)
            if done.done() and not stats_written:  # the clock finished: report at once
                write_all_stats()
                stats_written = True
        stopped = [n for n in requests if n in (signal.SIGINT, signal.SIGTERM)]
        if stopped:
            status = 128 + stopped[0]
            sys.stderr.write(f"siad-sim node process stopped by {signal.Signals(stopped[0]).name}\n")
    except ParameterError as exc:
        sys.stderr.write(f"{exc}\n")
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 130
    except NodeFault as exc:  # a fault in a node: one clear line, the run reports it
        sys.stderr.write(f"siad-sim node fault in {exc.node_name}: {exc}\n")
        if os.environ.get("SIAD_SIM_DEBUG"):
            raise
        status = 1
    except Exception as exc:
        sys.stderr.write(f"siad-sim node fault during start-up or reset: {type(exc).__name__}: {exc}\n")
        if os.environ.get("SIAD_SIM_DEBUG"):
            raise
        status = 1
    finally:
        write_all_stats()
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return status
