"""`siad-sim run`: starts the node graph, flies one run in lockstep, and stops it cleanly.

There is no `ros2 launch` here, so this module does its job:
- Processes. The flight software under test (deploy logic) and the recorder
  always run in their own OS processes. The simulation nodes (clock,
  trajectory, aero, attitude, sensors) run composed in one process by default
  (separate nodes, one executor), or each in its own with process_per_node.
- Isolation. Each run gets a ROS domain no other siad-sim run on this machine
  holds (a lock file per domain), with localhost-only discovery.
- Start. Every node announces READY once its publishers matched the expected
  subscribers (the topology below); the clock starts sim time after that.
- Faults. A process that exits early, or a node that stops acknowledging steps
  (the clock's ack_timeout_s), stops the run: the summary names the node,
  the exit status is 1, and the recording up to the fault is kept. Ctrl-C
  (SIGINT/SIGTERM) stops the run the same way with exit status 130. Children
  get PR_SET_PDEATHSIG, so none outlives this process.
- End. The recorder is stopped only after it has received every message the
  publishers report having sent; then DIR/summary.json is written.
- Many runs, one graph (RunOptions.session, used by `campaign --graph`). A run that ends
  without a fault parks the graph instead of stopping it: once the recorder holds every
  message, it finishes the run's bag and records nothing until the next run. The next run
  with the same GraphSession resets the parked graph (Run.reset): the recorder
  switches to the new bag, every node process builds its nodes anew from the new run's
  params file (SIGHUP; nodes.lockstep.run_nodes), and the supervisor publishes RunReset on
  /siad/run, which a team's external flight software answers with READY (next_step =
  RunReset.sequence; docs/fsw_interface.md). A node that does not come back READY is a named
  fault of that run; after any fault the graph is stopped and the next run starts a fresh one.
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..config import schema
from ..config.rosparams import fsw_parameters, schema_parameters
from ..errors import ConfigurationError, FlightSoftwareError
from ..fileio import write_atomic
from ..interface import topics
from ..interface.contract import READY_STEP
from .domains import DomainLock

SIM_NODES = ("clock", "trajectory", "aero", "attitude", "sensors")
NODE_NAMES = {
    "clock": "siad_clock",
    "trajectory": "siad_trajectory",
    "aero": "siad_aero",
    "attitude": "siad_attitude",
    "sensors": "siad_sensors",
    "deploy_logic": "siad_deploy_logic",
    "recorder": "siad_recorder",
    "rerun_bridge": "siad_rerun_bridge",
    "sensor_replay": "siad_sensors",
}
PARTICIPANTS = ("trajectory", "aero", "attitude", "sensors", "deploy_logic")
SUBSCRIBERS = {
    # topic: nodes that subscribe to it (the recorder records every topic; see topics.TYPES;
    # the clock reads acknowledgements from the data topics of ros_support.ACK_TOPICS)
    topics.CLOCK: ("trajectory", "deploy_logic"),
    topics.TRAJECTORY: ("aero", "attitude", "sensors"),
    topics.AERO: ("trajectory", "attitude", "clock"),
    topics.PITCH: ("aero", "sensors", "clock"),
    topics.AIR_DATA: ("deploy_logic", "clock"),
    topics.DEPLOY_COMMAND: ("aero",),
    topics.DEPLOY_STATUS: ("aero", "clock"),
    topics.VEHICLE_EVENTS: ("supervisor",),
    topics.STEP_ACK: ("clock",),
}
REPLAY_SUBSCRIBERS = {
    # --replay-sensors: only the clock, the recorded sensor stream and the deploy logic
    topics.CLOCK: ("sensor_replay", "deploy_logic"),
    topics.AIR_DATA: ("deploy_logic", "clock"),
    topics.DEPLOY_COMMAND: (),
    topics.DEPLOY_STATUS: ("clock",),
    topics.VEHICLE_EVENTS: ("supervisor",),
    topics.STEP_ACK: ("clock",),
}


@dataclass
class RunOptions:
    out_dir: Path
    process_per_node: bool = False
    rerun: str | None = None  # None, "spawn" or a gRPC address for the live viewer
    write_rrd: bool = True
    quiet: bool = False
    ros_domain: int | None = None  # None: the first free one in DOMAIN_RANGE
    replay_sensors: str | None = None  # a recording whose AirData feeds the deploy logic
    extra_env: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)  # run.* schema keys -> value (default: the schema's)
    started: float | None = None  # time.monotonic() when the command started (for the timing)
    session: GraphSession | None = None  # keep the graph up after the run for the next one

    def setting(self, key: str):
        """A run.* setting (config/schema.py): the given value, else the schema's default."""
        return self.settings.get(key, schema.param(key).default)


def run_option_values(options: RunOptions) -> dict:
    """The run options as schema values (the run.* keys of config/schema.py)."""
    return {p.key: options.setting(p.key) for p in schema.PARAMS if not p.scenario}


def node_parameters(
    spec,
    options: RunOptions,
    stats_dir: Path,
    bag_dir: Path,
    fsw_node: str | None = None,
    sequence: int = 0,
) -> dict:
    """The ros__parameters of every node for this run (a standard ROS 2 params file).

    The user parameters come from the schema (config.rosparams); the rest is the
    orchestrator's plumbing: expected subscribers, stats files, participants, the bag, and
    which node is the flight software (FSW_NODE: an external one's name)."""
    external = spec.fsw.kind == "external"
    lockstep = options.setting("run.realtime_factor") is None
    fsw = (fsw_node or spec.fsw.node or "") if external else NODE_NAMES["deploy_logic"]
    topology = REPLAY_SUBSCRIBERS if options.replay_sensors else SUBSCRIBERS
    if external:  # a team's node need not subscribe to /clock
        topology = {**topology, topics.CLOCK: tuple(n for n in topology[topics.CLOCK] if n != "deploy_logic")}
    subscribers = {t: len(s) + 1 for t, s in topology.items()}  # + the recorder
    if options.rerun:
        for t in BRIDGE_TOPICS:
            subscribers[t] += 1
    expected = [f"{t}={n}" for t, n in subscribers.items()]
    params = schema_parameters(spec.values, run_option_values(options), spec.sensor_seed)

    def plumbing(name, **extra):
        return {
            "expected_subscribers": list(expected),
            "stats_file": str(stats_dir / f"{name}.json"),
            **extra,
        }

    for key, node in (
        ("clock", "siad_clock"),
        ("trajectory", "siad_trajectory"),
        ("aero", "siad_aero"),
        ("attitude", "siad_attitude"),
        ("sensors", "siad_sensors"),
    ):
        params[node].update(plumbing(key))
    participants = [NODE_NAMES[p] for p in PARTICIPANTS if p != "deploy_logic"]
    if lockstep:
        participants.append(fsw)
    params["siad_clock"].update(
        participants=participants,
        fsw_node=fsw,
        start_gates=["siad_supervisor"] if external else [""],
        # the team's node and the supervisor outlive a run of a parked graph (GraphSession)
        persistent_nodes=[fsw, "siad_supervisor"] if external else [""],
        ready_sequence=sequence,
    )
    params["siad_aero"].update(wait_for_deploy_logic=lockstep, fsw_node=fsw)
    params["siad_deploy_logic"].update(plumbing("deploy_logic"), **fsw_parameters(spec.fsw))
    params["siad_recorder"]["output_dir"] = str(bag_dir)
    if options.rerun:
        params["siad_rerun_bridge"] = {"viewer": options.rerun}
    if options.replay_sensors:
        params["siad_clock"]["participants"] = (
            ["siad_sensors", "siad_deploy_logic"] if lockstep else ["siad_sensors"]
        )
        params["siad_sensors"] = {
            "rate_hz": params["siad_sensors"]["rate_hz"],
            **plumbing("sensor_replay"),
            "bag": str(options.replay_sensors),
        }
    order = [*NODE_NAMES.values(), "siad_recorder", "siad_rerun_bridge"]
    ordered = sorted(params, key=lambda n: order.index(n) if n in order else len(order))
    return {name: {"ros__parameters": params[name]} for name in ordered}


def write_summary(out: Path, summary: dict) -> None:
    """DIR/summary.json, atomically; a failed write raises RecordingError (exit status 1)."""
    write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")


class OutLock:
    """Holds the run folder for one run: DIR/.siad-sim.lock, locked while the run lives, so
    that a second run on the same --out stops at once (exit 2) instead of mixing files."""

    def __init__(self, out: Path):
        self.path = out / ".siad-sim.lock"
        try:
            self._handle = open(self.path, "w")
        except OSError as exc:
            raise ConfigurationError(
                f"--out {out}: cannot write there ({exc.strerror}); accepted is a writable folder"
            ) from None
        try:
            fcntl.flock(self._handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._handle.close()
            raise ConfigurationError(
                f"--out {out}: another siad-sim run is using it; accepted is a folder no run is using"
            ) from None

    def release(self) -> None:
        self._handle.close()


def discovery_range() -> str:
    """ROS_AUTOMATIC_DISCOVERY_RANGE for siad-sim's own processes.

    With siad-sim's config/fastdds.xml in force (loopback-only UDP, fast unicast discovery),
    SYSTEM_DEFAULT leaves the XML authoritative: LOCALHOST would make rmw_fastrtps add its own
    transports and peers on top of it. With anyone else's profiles file, LOCALHOST keeps the
    graph on this host."""
    ours = Path(__file__).resolve().parents[2] / "config" / "fastdds.xml"
    configured = os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE", "")
    try:
        same = bool(configured) and Path(configured).resolve() == ours.resolve()
    except OSError:
        same = False
    return "SYSTEM_DEFAULT" if same else "LOCALHOST"


def fsw_environment(spec, lockstep: bool) -> dict:
    """What siad-sim tells a flight-software command it starts (docs/fsw_interface.md)."""
    return {
        "SIAD_SIM_PHYSICS_HZ": repr(1.0 / spec.case.dt),
        "SIAD_SIM_FSW_RATE_HZ": repr(spec.deploy.logic_rate_hz),
        "SIAD_SIM_MODE": "lockstep" if lockstep else "paced",
        "PYTHONUNBUFFERED": "1",
    }


def default_parameters() -> dict:
    """node_parameters of the default scenario without the run-specific paths."""
    from ..config.scenario import default_scenario

    spec = default_scenario().nominal()
    params = node_parameters(spec, RunOptions(out_dir=Path("DIR")), Path("DIR/stats"), Path("DIR/bag"))
    for values in params.values():
        values["ros__parameters"].pop("stats_file", None)
        values["ros__parameters"].pop("output_dir", None)
    return params


BRIDGE_TOPICS = (
    topics.PITCH,
    topics.AIR_DATA,
    topics.TRAJECTORY,
    topics.AERO,
    topics.DEPLOY_COMMAND,
    topics.VEHICLE_EVENTS,
    topics.DEPLOY_STATUS,
)


class Supervisor:
    """The orchestrator's own rclpy node: hears vehicle events and the recorder's progress."""

    def __init__(self, domain: int, on_event=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from siad_msgs.msg import RecorderStatus, VehicleEvent

        from ..nodes.lockstep import qos_for

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(
            "siad_supervisor", context=self.context, start_parameter_services=False, enable_rosout=False
        )
        self.events = []
        self.recorder_counts = None
        self.recorder_output_dir: str | None = None  # the bag those counts are of ('' : none)
        self.recorder_publishers: dict = {}  # topic: publishers the recorder is matched with
        self._gate = None
        self._reset_pub = None
        self.gate_published = 0
        self.on_event = on_event
        self.node.create_subscription(
            VehicleEvent, topics.VEHICLE_EVENTS, self._event, qos_for(topics.VEHICLE_EVENTS)
        )
        status_qos = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        self.node.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self._status, status_qos)
        # Sim time's progress comes from the recorder's status (every 0.1 s), not from a /clock
        # subscription: one reader fewer on the busiest topic, and no wake-up of this process
        # at every step.
        self.last_clock: float | None = None  # monotonic time /clock's recorded count last grew
        self.last_status: float | None = None  # ... and of the latest recorder status
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _event(self, msg):
        self.events.append(msg)
        if self.on_event:
            self.on_event(msg)

    def clock_stalled(self, limit_s: float) -> str | None:
        """A fault if sim time started and has not advanced for LIMIT_S of wall time (as the
        recorder saw it), or if the recorder's status stopped coming for that long."""
        now = time.monotonic()
        if self.last_status is not None and now - self.last_status > 2.0 * limit_s:
            silent = now - self.last_status
            return f"the recorder has sent no status for {silent:.1f} s of wall time (its process hangs)"
        if self.last_clock is None or now - self.last_clock <= limit_s:
            return None
        return (
            f"the clock has not advanced for {now - self.last_clock:.1f} s of wall time (its process hangs)"
        )

    def _status(self, msg):
        counts = dict(zip(msg.topics, msg.counts))
        now = time.monotonic()
        self.last_status = now
        if counts.get(topics.CLOCK, 0) > (self.recorder_counts or {}).get(topics.CLOCK, 0):
            self.last_clock = now
        self.recorder_counts = counts
        self.recorder_output_dir = msg.output_dir
        self.recorder_publishers = dict(zip(msg.topics, msg.publishers))

    def new_run(self) -> None:
        """Forget the run before (a parked graph's next run): its events, gate and clock."""
        self.events = []
        self.gate_published = 0
        self.last_clock = None

    def announce_run(self, run: int, sequence: int, params_file: Path) -> None:
        """RunReset on /siad/run (reliable, transient local, depth 1): the run a team's node
        resets to (docs/fsw_interface.md)."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from siad_msgs.msg import RunReset

        from ..nodes.lockstep import to_stamp

        if self._reset_pub is None:
            qos = QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
            )
            self._reset_pub = self.node.create_publisher(RunReset, topics.RUN_RESET, qos)
        self._reset_pub.publish(
            RunReset(stamp=to_stamp(time.time()), run=run, sequence=sequence, params_file=str(params_file))
        )

    def spin(self, seconds: float):
        self.executor.spin_once(timeout_sec=seconds)

    def open_start_gate(self, sequence: int = 0):
        """READY of the supervisor: the clock may start (an external flight software checked).
        SEQUENCE: the graph's runs before this one (its READY's next_step; nodes/clock.py)."""
        from siad_msgs.msg import StepAck

        from ..nodes.lockstep import qos_for

        if self._gate is None:
            self._gate = self.node.create_publisher(StepAck, topics.STEP_ACK, qos_for(topics.STEP_ACK))
        self._gate.publish(StepAck(step=READY_STEP, next_step=sequence, node="siad_supervisor"))
        self.gate_published += 1

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def read_json(path: Path) -> dict:
    """A JSON object from PATH, {} if it is missing or unfinished."""
    try:
        value = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    return value if isinstance(value, dict) else {}


def process_state(pid: int) -> str:
    """The state letter of process PID (R, S, D, T, Z, ...; '' if it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return ""


def _die_with_parent():
    """preexec_fn: SIGTERM the child if this process dies, and give it its own process group."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    os.setpgrp()


@dataclass
class Child:
    name: str  # process label
    nodes: tuple  # node keys it hosts
    process: subprocess.Popen
    log: Path


class _StartFault(Exception):
    """A process died, or the user interrupted, before sim time started."""


class GraphSession:
    """A graph kept up between runs (module docstring, "Many runs, one graph").

    Run(spec, RunOptions(..., session=session)).execute() starts the graph on its first call
    and parks it after a run without a fault; the next call with a spec of the same process
    layout resets the parked graph instead of starting processes. close() stops it (nothing is
    recording then: a parked graph's last bag is finished). The session's folder holds the
    processes' logs and the control file (nodes.lockstep.CONTROL_ENV)."""

    def __init__(self):
        import tempfile

        self.dir = Path(tempfile.mkdtemp(prefix="siad-graph-session-"))
        self.control = self.dir / "control.json"
        self.parked: dict | None = None
        self.sequence = 0  # runs the parked graph flew
        self.graphs_started = 0
        self.resets = 0
        self.no_reuse: list = []  # layout keys whose flight software did not reset: fresh graphs

    def write_control(self, sequence: int, params_file: str = "", output_dir: str = "") -> None:
        write_atomic(
            self.control,
            json.dumps({"sequence": sequence, "params_file": params_file, "output_dir": output_dir}) + "\n",
        )

    def take(self, key) -> dict | None:
        """The parked graph if it can fly a run with this layout KEY, else None: a parked graph
        of another layout, or with a process that died while it was parked, is stopped."""
        if self.parked is not None and (
            self.parked["key"] != key or any(c.process.poll() is not None for c in self.parked["children"])
        ):
            self.close_graph()
        parked, self.parked = self.parked, None
        return parked

    def reusable(self, key) -> bool:
        return key not in self.no_reuse

    def park(self, graph: dict, sequence: int) -> None:
        self.parked, self.sequence = graph, sequence

    def close_graph(self) -> None:
        """Stop the parked graph's processes (phase 2 for the nodes, SIGINT for the recorder)."""
        parked, self.parked = self.parked, None
        if parked is None:
            return
        children = parked["children"]
        recording = [c for c in children if c.name in ("recorder", "rerun_bridge")]
        Run.stop([c for c in children if c not in recording], {"fsw": signal.SIGINT}, signal.SIGUSR2)
        Run.stop(recording, {}, signal.SIGINT)
        parked["supervisor"].close()
        parked["lock"].release()

    def close(self) -> None:
        import shutil

        self.close_graph()
        shutil.rmtree(self.dir, ignore_errors=True)


class Run:
    """One run of the graph (see the module docstring)."""

    def __init__(self, spec, options: RunOptions):
        self.spec, self.options = spec, options
        self.out = options.out_dir
        self.children: list[Child] = []
        self.interrupted = False
        self.lockstep = options.setting("run.realtime_factor") is None
        self.fsw_socket = None
        self.fsw_node = NODE_NAMES["deploy_logic"]
        self.start_deadline = time.monotonic() + options.setting("run.start_timeout_s")
        self.session = options.session
        self.graph = {"sequence": 0, "fresh": True}  # the graph's runs before this one
        self.park_problem: str | None = None  # why the graph could not be kept after the run
        self.logs_dir = (self.session.dir if self.session else self.out) / "logs"

    def reuse_key(self) -> tuple:
        """What a parked graph must share with this run to fly it: the process layout."""
        fsw = self.spec.fsw
        return (
            self.options.process_per_node,
            fsw.kind == "external",
            tuple(fsw.command or ()),
            fsw.node,
            fsw.cwd,
            self.options.rerun,
            self.options.replay_sensors,
            self.lockstep,
            # a team's node learns the rates from its environment (fsw_environment), at its start
            fsw_environment(self.spec, self.lockstep) if fsw.kind == "external" else None,
        )

    # -- the flight software -------------------------------------------------------------------
    def start_flight_software(self, env: dict, domain: int) -> str | None:
        """Start (or wait for) an external flight software and find its node; its name."""
        from .fsw_socket import FswSocket

        fsw = self.spec.fsw
        if fsw.kind != "external":
            return None
        self.fsw_socket = FswSocket(self.supervisor.node, fsw.node, self.lockstep)
        if fsw.attach and not self.options.quiet:
            print(
                f"siad-sim run: waiting for the flight software node {fsw.node} in ROS domain {domain} "
                f"(ROS_DOMAIN_ID={domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)",
                flush=True,
            )
        if fsw.command is not None:
            logs = self.logs_dir
            logs.mkdir(parents=True, exist_ok=True)
            # a team's node runs as the contract tells teams to run theirs (LOCALHOST)
            child_env = {**env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
            child_env.update(fsw_environment(self.spec, self.lockstep))
            if fsw.node:
                child_env["SIAD_SIM_FSW_NODE"] = fsw.node
            log = logs / "fsw.log"
            with open(log, "w") as handle:
                try:
                    process = subprocess.Popen(
                        list(fsw.command),
                        cwd=fsw.cwd,
                        env=child_env,
                        stdout=handle,
                        stderr=subprocess.STDOUT,
                        stdin=subprocess.DEVNULL,
                        preexec_fn=_die_with_parent,
                    )
                except OSError as exc:
                    raise _StartFault(
                        f"flight software command {fsw.command[0]!r} cannot be started ({exc.strerror})"
                    ) from None
            self.children.append(Child("fsw", ("fsw",), process, log))
        self.fsw_node = self.fsw_socket.discover(self.supervisor.spin, self.start_deadline, self._alive)
        return self.fsw_node

    def stall_limit_s(self) -> float:
        """Wall seconds without a new /clock step after which the clock's process is hung: the
        ack timeout (a participant would have been reported by then) plus 0.5 s, or two paced
        steps if those are longer."""
        limit = self.options.setting("run.ack_timeout_s") + 0.5
        factor = self.options.setting("run.realtime_factor")
        if factor is not None:
            limit = max(limit, 2.0 * self.spec.case.dt / factor)
        return limit

    def node_name(self, key: str) -> str:
        return self.fsw_node if key == "fsw" else NODE_NAMES[key]

    def _alive(self) -> None:
        """Raise _StartFault if a child died or the user interrupted (during the start)."""
        if self.interrupted:
            raise _StartFault("interrupted (SIGINT/SIGTERM)")
        for c in self.children:
            status = c.process.poll()
            if status is not None:
                raise _StartFault(self.describe_exit(c, status))

    # -- processes ---------------------------------------------------------------------------------
    def layout(self):
        if self.options.replay_sensors:
            return [
                ("sim", ("clock", "sensor_replay")),
                ("deploy_logic", ("deploy_logic",)),
                ("recorder", ("recorder",)),
            ]
        if self.options.process_per_node:
            groups = [(n, (n,)) for n in SIM_NODES]
        else:
            groups = [("sim", SIM_NODES)]
        if self.spec.fsw.kind != "external":
            groups.append(("deploy_logic", ("deploy_logic",)))
        groups.append(("recorder", ("recorder",)))
        if self.options.rerun:
            groups.append(("rerun_bridge", ("rerun_bridge",)))
        return groups

    def command(self, nodes, params_file):
        python = sys.executable
        if nodes == ("recorder",):
            head = [python, "-m", "siad_sim_nodes.nodes.recorder"]
        elif nodes == ("rerun_bridge",):
            head = [python, "-m", "siad_sim_nodes.nodes.rerun_bridge"]
        else:
            head = [python, "-m", "siad_sim_nodes.nodes.composed", ",".join(nodes)]
        return head + ["--ros-args", "--params-file", str(params_file), "--log-level", "warn"]

    def start(self, env, params_file):
        logs = self.logs_dir
        logs.mkdir(parents=True, exist_ok=True)
        # The recorder first, so that it is up before the first publisher is matched.
        for name, nodes in sorted(self.layout(), key=lambda g: g[0] != "recorder"):
            log = logs / f"{name}.log"
            handle = open(log, "w")
            process = subprocess.Popen(
                self.command(nodes, params_file),
                env=env,
                stdout=handle,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                preexec_fn=_die_with_parent,
            )
            handle.close()
            self.children.append(Child(name, nodes, process, log))

    def child(self, name):
        """The child process NAME, or None if it was not started (a fault before it)."""
        return next((c for c in self.children if c.name == name), None)

    @staticmethod
    def signal(children, signum, by_name=None):
        for c in children:
            if c.process.poll() is None:
                c.process.send_signal((by_name or {}).get(c.name, signum))

    @staticmethod
    def stop(children, by_name, signum, grace=5.0):
        """Signal CHILDREN (BY_NAME: a child's own signal), wait up to GRACE s, then kill."""
        Run.signal(children, signum, by_name)
        deadline = time.monotonic() + grace
        for c in children:
            try:
                c.process.wait(timeout=max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.process.kill()
                c.process.wait()

    def stopped(self) -> list[Child]:
        """Children frozen by SIGSTOP or SIGTSTP (state T in /proc)."""
        return [c for c in self.children if c.process.poll() is None and process_state(c.process.pid) in "Tt"]

    def kill_stopped(self) -> None:
        for c in self.stopped():
            c.process.kill()
            c.process.wait()

    def kill_all(self):
        for c in self.children:
            if c.process.poll() is None:
                c.process.kill()
        for c in self.children:
            try:
                c.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass

    # -- the run -------------------------------------------------------------------------------------
    def execute(self) -> dict:
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigurationError(
                f"--out {self.out}: cannot create it ({exc.strerror}); accepted is a writable folder"
            ) from None
        out_lock = OutLock(self.out)
        try:
            return self._execute()
        finally:
            out_lock.release()

    def _execute(self) -> dict:
        stats_dir, bag_dir = self.out / "stats", self.out / "bag"
        if bag_dir.exists() and any(bag_dir.iterdir()):
            raise ConfigurationError(
                f"--out {self.out}: holds a recording already; accepted is a new or empty folder"
            )
        params_file = (self.out / "params.yaml").resolve()
        session = self.session
        parked = session.take(self.reuse_key()) if session is not None else None
        sequence = session.sequence if parked is not None else 0
        self.graph = {"sequence": sequence, "fresh": parked is None}
        if parked is not None:
            lock, env = parked["lock"], parked["env"]
            self.supervisor, self.children = parked["supervisor"], parked["children"]
            self.fsw_socket, self.fsw_node = parked["fsw_socket"], parked["fsw_node"]
            self.supervisor.new_run()
            self.supervisor.on_event = None if self.options.quiet else self._print_event
        else:
            lock = DomainLock(self.options.ros_domain)
            env = os.environ.copy()
            discovery = discovery_range()
            env.update(
                {
                    "ROS_DOMAIN_ID": str(lock.domain),
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": discovery,
                    "PYTHONUNBUFFERED": "1",
                }
            )
            env.update(self.options.extra_env)
            if session is not None:
                from ..nodes.lockstep import CONTROL_ENV

                env[CONTROL_ENV] = str(session.control)
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
        started = time.monotonic()
        self.marks = {"command": self.options.started or started}
        fault = None
        published = {}
        parked_now = False
        stats_dir.mkdir(parents=True, exist_ok=True)
        handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        if parked is None:
            self.supervisor = Supervisor(lock.domain, None if self.options.quiet else self._print_event)
        try:
            try:
                for s in handlers:
                    signal.signal(s, self._on_signal)
                if parked is not None:
                    self.reset(sequence, params_file, stats_dir, bag_dir)
                else:
                    if session is not None:
                        session.graphs_started += 1
                    fsw_node = self.start_flight_software(env, lock.domain)
                    self.write_params(params_file, stats_dir, bag_dir, fsw_node)
                    self.start(env, params_file)
                    if self.fsw_socket is not None:
                        self.fsw_socket.check(self.supervisor.spin, self.start_deadline, self._alive)
                        self.fsw_socket.wait_until_recorded(
                            self.supervisor.spin, self.start_deadline, self._alive, self.supervisor
                        )
                        self.supervisor.announce_run(self.spec.index, 0, params_file)
                        self.supervisor.open_start_gate()
                write_atomic(
                    self.out / "processes.json",
                    json.dumps(
                        {
                            "ros_domain": lock.domain,
                            "orchestrator": os.getpid(),
                            "processes": {
                                c.name: {"pid": c.process.pid, "nodes": [self.node_name(n) for n in c.nodes]}
                                for c in self.children
                            },
                        },
                        indent=2,
                    )
                    + "\n",
                )
                fault = self.supervise(stats_dir)
                self.marks["end"] = time.monotonic()
            except _StartFault as exc:
                fault = str(exc)
            except FlightSoftwareError as exc:
                fault = str(exc)
            if fault is None and session is not None and session.reusable(self.reuse_key()):
                published = self.park(stats_dir, bag_dir, sequence)
                parked_now = published is not None
            if not parked_now:
                fault, published = self.shut_down(fault, stats_dir)
        finally:
            for s, h in handlers.items():
                signal.signal(s, h)
            self.events = list(self.supervisor.events)
            if parked_now:
                session.park(
                    {
                        "key": self.reuse_key(),
                        "lock": lock,
                        "env": env,
                        "supervisor": self.supervisor,
                        "children": self.children,
                        "fsw_socket": self.fsw_socket,
                        "fsw_node": self.fsw_node,
                    },
                    sequence + 1,
                )
            else:
                self.kill_all()
                self.supervisor.close()
                lock.release()
        self.marks["stopped"] = time.monotonic()
        step0 = read_json(stats_dir / "clock.json").get("step0_monotonic")
        if step0 is not None:  # CLOCK_MONOTONIC, the same clock in every process
            self.marks["step0"] = step0
        if session is not None and fault is not None and sequence > 0 and " did not reset: " in fault:
            session.no_reuse.append(self.reuse_key())  # one lost run, not every second one
        summary = self.summarize(
            stats_dir, bag_dir, published, fault, time.monotonic() - started, lock.domain
        )
        if parked_now and summary["status"] != "ok":  # e.g. an incomplete recording: start afresh
            session.close_graph()
            summary["graph"]["parked"] = False
        write_summary(self.out, summary)
        return summary

    def shut_down(self, fault, stats_dir: Path):
        """Stop the graph in phases, so that the recorder gets everything; (fault, published)."""
        sim = [c for c in self.children if c.name not in ("recorder", "rerun_bridge", "fsw")]
        team = [c for c in self.children if c.name == "fsw"]
        quick = fault is not None  # a fault or an interrupt: end within about a second
        self.kill_stopped()  # a frozen process answers no signal
        self.signal(sim, signal.SIGUSR1)  # phase 1: write stats, keep serving the recorder
        published = self.all_published(self.wait_for_stats(stats_dir, sim, 0.3 if quick else 3.0))
        self.wait_for_recorder(published, timeout=0.5 if quick else 20.0)
        self.stop(sim + team, {"fsw": signal.SIGINT}, signal.SIGUSR2, grace=1.0 if quick else 5.0)
        self.kill_stopped()
        # A node may still have published between its phase-1 stats and its exit (paced mode:
        # the last step's acknowledgements race the end): count again from the final stats.
        final = self.all_published(stats_dir)
        if final != published:
            self.wait_for_recorder(final, timeout=0.5 if quick else 5.0)
            published = final
        self.stop(
            [c for c in self.children if c.name in ("recorder", "rerun_bridge")],
            {},
            signal.SIGINT,
            grace=2.5 if quick else 15.0,
        )
        recorder = self.child("recorder")
        if fault is None and recorder is not None and recorder.process.returncode not in (0, None):
            fault = self.describe_exit(recorder, recorder.process.returncode)  # e.g. the disk is full
        if fault is None and self.interrupted:  # SIGINT/SIGTERM during the shutdown phases
            fault = "interrupted (SIGINT/SIGTERM)"
        return fault, published

    # -- many runs, one graph -------------------------------------------------------------------
    def _recorder_at(self, output_dir: str, what: str) -> None:
        """Until the recorder's status reports OUTPUT_DIR (_StartFault after the start timeout)."""
        deadline = time.monotonic() + self.options.setting("run.start_timeout_s")
        while self.supervisor.recorder_output_dir != output_dir:
            self._alive()
            if time.monotonic() >= deadline:
                raise _StartFault(f"reset: the recorder did not {what} in time (process 'recorder' hangs)")
            self.supervisor.spin(0.02)

    def write_params(self, params_file: Path, stats_dir: Path, bag_dir: Path, fsw_node, sequence: int = 0):
        """The run's ros__parameters file (node_parameters)."""
        params = node_parameters(self.spec, self.options, stats_dir, bag_dir, fsw_node, sequence)
        write_atomic(params_file, yaml.safe_dump(params, sort_keys=False))

    def reset(self, sequence: int, params_file: Path, stats_dir: Path, bag_dir: Path) -> None:
        """Fly this run on the parked graph: the recorder switches to this run's bag first (so
        it records the first READY), then every node process rebuilds its nodes from this run's
        params file, and the supervisor announces the run to a team's node and opens its gate."""
        session = self.session
        session.resets += 1
        self.write_params(params_file, stats_dir, bag_dir, self.fsw_node, sequence)
        session.write_control(sequence, str(params_file), str(bag_dir))
        self.signal([self.child("recorder")], signal.SIGHUP)
        self._recorder_at(str(bag_dir), "start the run's bag")
        self.marks["recorder_switched"] = time.monotonic()
        if self.fsw_socket is not None:
            self.fsw_socket.received.clear()
        self.signal(
            [c for c in self.children if c.name not in ("recorder", "rerun_bridge", "fsw")], signal.SIGHUP
        )
        if self.fsw_socket is not None:
            self.supervisor.announce_run(self.spec.index, sequence, params_file)
            self.supervisor.open_start_gate(sequence)

    def park(self, stats_dir: Path, bag_dir: Path, sequence: int) -> dict | None:
        """End a run without stopping the graph; the published counts, or None if the graph
        cannot be parked (self.park_problem says why; the graph is then shut down as usual,
        which reports what was lost).

        1. The nodes are destroyed, each writing its final stats first, and none is left in the
           supervisor's view of the ROS graph: nothing is published after the counts of step 2,
           and a publisher of the next run cannot count a subscription of this one as matched.
        2. The recorder holds every message the stats and the team's node count.
        3. The recorder finishes the bag."""
        sim = [c for c in self.children if c.name not in ("recorder", "rerun_bridge", "fsw")]
        try:
            self.session.write_control(sequence)  # no params file: destroy the nodes
            self.signal(sim, signal.SIGHUP)
            self._wait_until_gone(sim)
            published = self.all_published(self.wait_for_stats(stats_dir, sim, 3.0))
            if self.interrupted or not self.wait_for_recorder(published, timeout=20.0):
                self.park_problem = "the recorder did not get every message in time"
                return None
            self.signal([self.child("recorder")], signal.SIGHUP)
            self._recorder_at("", "finish the run's bag")
        except _StartFault as exc:
            self.park_problem = str(exc)
            return None
        except Exception as exc:  # e.g. the control file cannot be written: shut down as usual
            self.park_problem = f"{type(exc).__name__}: {exc}"
            return None
        return published

    def _wait_until_gone(self, children) -> None:
        """Until the supervisor's view of the graph holds no endpoint of the nodes of CHILDREN."""
        gone = {self.node_name(n) for c in children for n in c.nodes}
        deadline = time.monotonic() + 10.0
        while True:
            self._alive()
            left = {
                info.node_name
                for topic in (*topics.TYPES, topics.RECORDER_STATUS)
                for infos in (
                    self.supervisor.node.get_publishers_info_by_topic(topic),
                    self.supervisor.node.get_subscriptions_info_by_topic(topic),
                )
                for info in infos
                if info.node_name in gone
            }
            if not left:
                return
            if time.monotonic() >= deadline:
                raise _StartFault(f"park: {', '.join(sorted(left))} still in the ROS graph after 10 s")
            self.supervisor.spin(0.01)

    def _on_signal(self, signum, frame):
        self.interrupted = True

    def supervise(self, stats_dir: Path):
        """Until the clock reports the end of the run; return a fault description or None."""
        clock_stats = stats_dir / "clock.json"
        next_watch = time.monotonic()
        while True:
            if self.fsw_socket is not None and time.monotonic() >= next_watch:
                next_watch = time.monotonic() + 0.5
                problem = self.fsw_socket.watch()
                if problem:
                    return problem
            if self.interrupted:
                return "interrupted (SIGINT/SIGTERM)"
            if clock_stats.exists():
                try:
                    clock = json.loads(clock_stats.read_text())
                except ValueError:  # being written
                    clock = {}
                if clock.get("finished"):
                    status = clock.get("exit_status", 0)
                    return None if status == 0 else f"lockstep timeout: {clock.get('fault')}"
            for c in self.children:
                status = c.process.poll()
                if status is not None:
                    return self.describe_exit(c, status)
            frozen = self.stopped()
            if frozen:
                c = frozen[0]
                nodes = ", ".join(self.node_name(n) for n in c.nodes)
                return f"process '{c.name}' ({nodes}) was stopped (SIGSTOP or SIGTSTP): it answers nothing"
            stall = self.supervisor.clock_stalled(self.stall_limit_s())
            if stall:  # a process on its way out explains a stall better: give it a moment
                deadline = time.monotonic() + 0.3
                while time.monotonic() < deadline:
                    exited = next((c for c in self.children if c.process.poll() is not None), None)
                    if exited is not None:
                        return self.describe_exit(exited, exited.process.returncode)
                    time.sleep(0.02)
                return stall
            self.supervisor.spin(0.02)

    def wait_for_stats(self, stats_dir: Path, children, timeout: float) -> Path:
        """Until every node of the living CHILDREN has written its stats (phase 1)."""
        wanted = [
            stats_dir / f"{n}.json"
            for c in children
            if c.process.poll() is None
            for n in c.nodes
            if n != "fsw"
        ]  # a team's node writes no stats
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not all(p.exists() for p in wanted):
            self.supervisor.spin(0.02)
        return stats_dir

    def describe_exit(self, child, status):
        tail = ""
        try:
            lines = [line for line in child.log.read_text().splitlines() if line.strip()]
            tail = lines[-1] if lines else ""
        except OSError:
            pass
        nodes = ", ".join(self.node_name(n) for n in child.nodes)
        marker = "FlightSoftwareError: "
        if marker in tail:  # the flight software under test broke the contract: name it first
            where = tail.split(" in ", 1)[1].split(":", 1)[0] if "node fault in " in tail else child.name
            exited = f"process '{child.name}' exited with status {status}"
            return f"{tail.split(marker, 1)[1]} (detected by {where}; {exited})"
        if status < 0:
            how = f"was killed by {signal.Signals(-status).name}"
        elif status > 128 and status - 128 in signal.valid_signals():
            how = f"exited with status {status} ({signal.Signals(status - 128).name})"
        else:
            how = f"exited with status {status}"
        return f"process '{child.name}' ({nodes}) {how}: {tail}".rstrip(": ")

    def all_published(self, stats_dir: Path) -> dict:
        """Messages per topic: the nodes' stats, the team's node as counted by the supervisor
        (an independent subscriber), and the supervisor's own start gate."""
        published = self.published_counts(stats_dir)
        if self.fsw_socket is not None:
            for topic, n in self.fsw_socket.published().items():
                published[topic] = published.get(topic, 0) + n
        if self.supervisor.gate_published:
            published[topics.STEP_ACK] = published.get(topics.STEP_ACK, 0) + self.supervisor.gate_published
        return published

    def published_counts(self, stats_dir: Path) -> dict:
        counts: dict = {}
        for path in sorted(stats_dir.glob("*.json")):
            try:
                stats = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            for topic, n in stats.get("published", {}).items():
                counts[topic] = counts.get(topic, 0) + n
        return counts

    def wait_for_recorder(self, published: dict, timeout=20.0):
        """Until the recorder's status shows every published message (or timeout)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            received = self.supervisor.recorder_counts
            if self.supervisor.recorder_output_dir not in (None, str(self.out / "bag")):
                received = None  # counts of another run's bag
            if received is not None and all(
                received.get(t, 0) >= n for t, n in published.items() if t in topics.TYPES
            ):
                return True
            recorder = self.child("recorder")
            if recorder is None or recorder.process.poll() is not None:
                return False
            self.supervisor.spin(0.05)
        return False

    def _print_event(self, msg):
        from siad_msgs.msg import VehicleEvent

        names = {
            VehicleEvent.SIAD_INFLATION_START: "SIAD inflation start",
            VehicleEvent.SIAD_INFLATED: "SIAD inflated",
            VehicleEvent.PARACHUTE_DEPLOYED: "parachute deployed",
            VehicleEvent.RUN_END: "run end",
            VehicleEvent.ALPHA_LIMIT_EXCEEDED: "|alpha| limit exceeded",
            VehicleEvent.MODEL_RANGE_EXCEEDED: "model range left",
            VehicleEvent.OUTSIDE_MODEL: "outside the pitch model",
            VehicleEvent.ENVELOPE_LIMIT_EXCEEDED: "alpha envelope limit exceeded",
        }
        sys.stderr.write(
            f"  t = {msg.sim_time:7.2f} s  Mach {msg.true_mach:5.3f}  "
            f"{names.get(msg.event, msg.event)}: {msg.detail}\n"
        )

    def summarize(self, stats_dir, bag_dir, published, fault, wall, domain) -> dict:
        from .summary import build_summary

        return build_summary(self, stats_dir, bag_dir, published, fault, wall, domain)
