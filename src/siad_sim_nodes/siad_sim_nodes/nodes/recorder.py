"""Recorder node: raw CDR of every topic of a run into a rosbag2 folder (metadata.yaml v9 + MCAP).

Parameters (declared and validated at start; bad values end the process with status 2):
- `output_dir` (string, required): the bag folder to create; must not exist or be empty.
- `topics` (string[], default: every topic of `topics.TYPES`, /clock included): topics to
  record; each must be a topic of `topics.TYPES`.
- `flush_interval_s` (double, default 1.0, in (0, 60]): wall seconds between chunk flushes.

The recorder keeps no ROS clock (no `use_sim_time` and so no TimeSource subscription of its
own): its times come from the /clock messages it records and the stamps inside the messages.

Subscriptions are raw (`raw=True`: the callback gets the CDR bytes) with the QoS of every
publisher of the graph (`nodes.lockstep.qos_for`: reliable, depth QUEUE_DEPTH, transient local for
the latched topics and the lockstep acks, volatile otherwise).
Each message goes to the MCAP with log time = the latest /clock received (0 before the first)
and publish time = its own leading `stamp`, read from the CDR bytes.

Offered QoS: when a topic's first message arrives, the profiles its publishers offer are taken
from the ROS graph (`get_publishers_info_by_topic`; DDS reports history `unknown`, depth 0) and
written into the topic's MCAP channel and metadata.yaml. Topics without messages get them from
the status ticks (empty if no publisher was ever seen). Type hashes (RIHS01) come from the
installed interface packages (see recording.definitions); they equal what publishers report as
`topic_type_hash`, and a mismatch is logged as a warning.

Flush bound: a message received at wall time t is in the file, inside a complete, CRC-checked
zstd chunk handed to the operating system, by t + flush_interval_s + STATUS_PERIOD_S (0.1 s) at
the latest: a flush happens in the first message callback, or failing that the first status
tick, after flush_interval_s since the previous flush. So a recorder killed by SIGKILL loses at
most the messages of the last flush_interval_s + 0.1 s (1.1 s by default), and
`siad-sim bag repair` recovers everything before. No fsync: SIGKILL does not lose the page
cache, a power cut can. A chunk also closes when it reaches 1 MiB uncompressed.

Progress: `siad_msgs/msg/RecorderStatus` on `topics.RECORDER_STATUS` every STATUS_PERIOD_S wall
seconds (reliable, transient local, depth 1): per-topic counts received and written so far.

Throughput: the node runs on rclpy's EventsExecutor. Measured on 2 cores, publisher and
recorder on one machine: it kept up with 8000 messages/s without loss (the most one Python
publisher could send alongside it); with the SingleThreadedExecutor messages were lost above
about 3000 messages/s.

Stop: SIGINT or SIGTERM. The node then takes whatever is still queued (until no message came for
DRAIN_QUIET_S, at most DRAIN_MAX_S), finishes the MCAP (summary) and writes metadata.yaml.
Orchestrators should wait until RecorderStatus shows the counts they published, then signal.

Many runs in one graph (`campaign --graph`): SIGHUP makes the recorder read the orchestrator's
control file (nodes.lockstep.CONTROL_ENV) and switch bags: it finishes the current bag (MCAP
summary, metadata.yaml) and starts recording to the control file's `output_dir`, or, when
that is '', records nothing until the next switch (between runs). RecorderStatus.output_dir
says which bag the counts are of, so the orchestrator knows when the switch took effect.

Disk full (or any failed write): the writer cuts the MCAP back to its last complete chunk
(recording.writer), the node stops recording at once and the process exits with status
EXIT_WRITE_FAILED after one line on stderr, `siad_recorder: error: BAG: cannot write the
recording (No space left on device) ...`, which names the bag and says to free space and run
`siad-sim bag repair`; the bag then holds everything flushed before.
"""

from __future__ import annotations

import signal
import sys
import threading
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..errors import ConfigurationError, RecordingError
from ..interface import topics
from ..interface.layouts import stamp_ns
from ..interface.messages import message_class
from ..recording.metadata import qos_dict
from ..recording.writer import BagWriter
from .lockstep import SIGNAL_LATENCY_S, qos_for

STATUS_PERIOD_S = 0.1
"""Wall seconds between RecorderStatus messages."""
DRAIN_QUIET_S = 0.2
"""After a stop signal: finish once no message arrived for this long (wall s)."""
DRAIN_MAX_S = 2.0
"""After a stop signal: finish after this long at the latest (wall s)."""
MAX_FLUSH_INTERVAL_S = 60.0
"""Largest accepted flush_interval_s (wall s)."""
EXIT_WRITE_FAILED = 1
"""Exit status when the recording could not be written (disk full, I/O error)."""

STATUS_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""QoS of RECORDER_STATUS: the latest status also reaches late subscribers."""


def offered_qos(profile: QoSProfile) -> dict:
    """An rclpy QoS profile (as the graph reports a publisher's) in rosbag2 v9 form."""
    return qos_dict(
        history=profile.history.name.lower(),
        depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds,
        lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


class RecorderNode(Node):
    """Records raw CDR of the configured topics into a rosbag2 folder; see the module docstring."""

    def __init__(self, *, parameter_overrides: list[Parameter] | None = None, **kwargs):
        super().__init__("siad_recorder", parameter_overrides=list(parameter_overrides or []), **kwargs)
        try:
            self.declare_parameter(
                "output_dir",
                "",
                ParameterDescriptor(description="bag folder to create (must not exist or be empty)"),
            )
            self.declare_parameter(
                "topics",
                list(topics.TYPES),
                ParameterDescriptor(description="topics to record (default: every topic of the run)"),
            )
            self.declare_parameter(
                "flush_interval_s",
                1.0,
                ParameterDescriptor(description="wall seconds between chunk flushes", dynamic_typing=True),
            )
        except InvalidParameterTypeException as exc:  # e.g. output_dir:=123
            raise ConfigurationError(str(exc)) from None
        output_dir = self.get_parameter("output_dir").value
        recorded = list(self.get_parameter("topics").value or [])
        flush = self.get_parameter("flush_interval_s").value
        if not output_dir:
            raise ConfigurationError(
                "parameter output_dir is missing; accepted is the path of a new bag folder"
            )
        unknown = [t for t in recorded if t not in topics.TYPES]
        if not recorded or unknown or len(set(recorded)) != len(recorded):
            raise ConfigurationError(
                f"parameter topics {recorded!r} is not accepted; accepted is "
                f"a list of distinct topics of {', '.join(topics.TYPES)}"
            )
        if (
            isinstance(flush, bool)
            or not isinstance(flush, (int, float))
            or not 0.0 < flush <= MAX_FLUSH_INTERVAL_S
        ):
            raise ConfigurationError(
                f"parameter flush_interval_s {flush!r} is not accepted; "
                f"accepted is a number of wall seconds in "
                f"(0, {MAX_FLUSH_INTERVAL_S:g}]"
            )
        self._flush_interval_s = float(flush)

        self._topics = recorded
        self._output_dir = ""
        self._writer = self._open(output_dir)
        self.failure: RecordingError | None = None
        """Set when a write failed; the node then records nothing more."""
        self._clock_ns = 0
        self._hash_checked: set[str] = set()
        self._subscriptions_by_topic = {}
        for topic in recorded:
            self._subscriptions_by_topic[topic] = self.create_subscription(
                message_class(topics.TYPES[topic]),
                topic,
                self._callback(topic),
                qos_for(topic, subscriber=True),
                raw=True,
            )
        from siad_msgs.msg import RecorderStatus

        self._status_type = RecorderStatus
        self._status = self.create_publisher(RecorderStatus, topics.RECORDER_STATUS, STATUS_QOS)
        self.create_timer(STATUS_PERIOD_S, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"recording {len(recorded)} topics to {self._writer.folder} "
            f"(flush every {self._flush_interval_s:g} s)"
        )

    def _open(self, output_dir: str) -> BagWriter:
        writer = BagWriter(output_dir)
        for topic in self._topics:
            writer.declare_topic(topic, topics.TYPES[topic])
        self._output_dir = output_dir
        self._clock_ns = 0
        return writer

    @property
    def writer(self) -> BagWriter:
        return self._writer

    def switch(self, output_dir: str) -> None:
        """Finish the current bag and record to OUTPUT_DIR from now on ('' : record nothing
        until the next switch). BagError if OUTPUT_DIR holds files already."""
        self.close()
        self._output_dir = ""
        if output_dir and self.failure is None:
            self._writer = self._open(output_dir)
            self.get_logger().info(f"recording to {self._writer.folder}")
        self.publish_status()

    @property
    def received(self) -> int:
        """Messages received (and written) so far, all topics."""
        return sum(self._writer.counts.values())

    def _callback(self, topic: str):
        is_clock = topic == topics.CLOCK

        def on_message(data: bytes) -> None:
            writer = self._writer
            if self.failure is not None or writer.closed:  # closed: between the runs of a graph
                return
            stamp = stamp_ns(data)
            if is_clock:
                self._clock_ns = stamp
            if not writer.has_channel(topic):
                self._capture_offered_qos(topic)
            try:
                writer.write(topic, self._clock_ns, stamp, data)
                if time.time() - writer.last_flush_wall_time >= self._flush_interval_s:
                    writer.flush()
            except RecordingError as exc:
                self.failure = exc

        return on_message

    def _capture_offered_qos(self, topic: str) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return
        self._writer.set_offered_qos(topic, [offered_qos(i.qos_profile) for i in infos])
        if topic in self._hash_checked:
            return
        self._hash_checked.add(topic)
        ours = self._writer.type_hash(topic)
        theirs = {str(i.topic_type_hash) for i in infos} - {"INVALID"}
        if theirs and theirs != {ours}:
            self.get_logger().warning(
                f"{topic}: publishers report type hash {sorted(theirs)}, "
                f"the installed {topics.TYPES[topic]} has {ours}"
            )

    def _tick(self) -> None:
        if self.failure is not None:
            return
        if self._writer.closed:  # between runs: nothing to flush, but keep telling where it is
            self.publish_status()
            return
        if time.time() - self._writer.last_flush_wall_time >= self._flush_interval_s:
            try:
                self._writer.flush()
            except RecordingError as exc:
                self.failure = exc
                return
        for topic in self._topics:
            if not self._writer.has_channel(topic) and not self._writer.has_offered_qos(topic):
                self._capture_offered_qos(topic)
        self.publish_status()

    def publish_status(self) -> None:
        msg = self._status_type()
        msg.stamp.sec, msg.stamp.nanosec = divmod(self._clock_ns, 1_000_000_000)
        counts = self._writer.counts
        msg.topics = list(self._topics)
        msg.counts = [counts[t] for t in self._topics]
        # matched publishers: an orchestrator starts sim time only once the recorder hears
        # every publisher (a team's node discovered late would lose its first messages)
        msg.publishers = [self._subscriptions_by_topic[t].get_publisher_count() for t in self._topics]
        msg.bytes_written = self._writer.bytes_written
        msg.last_flush_wall_time = self._writer.last_flush_wall_time
        msg.output_dir = self._output_dir
        self._status.publish(msg)

    def drain(self, executor) -> None:
        """Take what is still queued: spin until DRAIN_QUIET_S without a message (<= DRAIN_MAX_S)."""
        start = last_change = time.monotonic()
        seen = self.received
        while time.monotonic() - start < DRAIN_MAX_S and time.monotonic() - last_change < DRAIN_QUIET_S:
            executor.spin_once(timeout_sec=0.02)
            if self.received != seen:
                seen, last_change = self.received, time.monotonic()

    def close(self) -> None:
        """Finish the MCAP and write metadata.yaml (idempotent; nothing after a failed write)."""
        if self._writer.closed or self.failure is not None:
            return
        try:
            path = self._writer.close()
        except RecordingError as exc:
            self.failure = exc
            return
        self.publish_status()
        self.get_logger().info(f"wrote {path}: {self.received} messages")


def control_output_dir() -> str:
    """The bag folder the orchestrator's control file names ('' : none); ConfigurationError if
    the file is missing or unreadable."""
    import json
    import os

    from .lockstep import CONTROL_ENV

    path = os.environ.get(CONTROL_ENV, "")
    try:
        with open(path) as handle:
            value = json.load(handle)["output_dir"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigurationError(
            f"switch requested, but control file {path!r} is unreadable ({exc})"
        ) from None
    if not isinstance(value, str):
        raise ConfigurationError(
            f"control file {path}: output_dir {value!r}: accepted is a folder path or ''"
        )
    return value


def main(args=None) -> int:
    """Entry point `siad_recorder` (ROS arguments: --ros-args -p output_dir:=DIR ...)."""
    stop = threading.Event()
    switches: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    signal.signal(signal.SIGHUP, lambda number, frame: switches.append(number))
    node = None
    try:
        try:
            node = RecorderNode()
        except ConfigurationError as exc:
            sys.stderr.write(f"siad_recorder: error: {exc}\n")
            return 2
        except RecordingError as exc:  # the disk is full before the first byte
            sys.stderr.write(f"siad_recorder: error: {exc}\n")
            return EXIT_WRITE_FAILED
        executor = EventsExecutor()
        executor.add_node(node)
        while not stop.is_set() and node.failure is None:
            executor.spin_once(timeout_sec=SIGNAL_LATENCY_S)  # also how late a signal is seen
            if switches:
                switches.clear()
                try:
                    node.switch(control_output_dir())
                except (ConfigurationError, RecordingError) as exc:
                    sys.stderr.write(f"siad_recorder: error: {exc}\n")
                    return 2 if isinstance(exc, ConfigurationError) else EXIT_WRITE_FAILED
        if node.failure is None:
            node.drain(executor)
            node.close()
        if node.failure is not None:
            sys.stderr.write(f"siad_recorder: error: {node.failure}\n")
            return EXIT_WRITE_FAILED
        return 0
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
