"""`siad-sim play`: publish a recording back onto ROS, with its sim time on /clock.

Messages go out in log-time order as the recorded CDR bytes (rclpy publishes serialized bytes
as they are), each on a publisher of its recorded type with the QoS of the live graph
(`nodes.lockstep.qos_for`: reliable, depth QUEUE_DEPTH, transient local where latched).

Sim time: if the recording holds /clock, its messages go out again at their place in log-time
order (each message's log time is the latest /clock the recorder had seen), so subscribers on
sim time see the recorded clock exactly. A recording without /clock gets a rosgraph_msgs/Clock
with the log time before every message whose log time is later than the last tick.

Pacing: at rate X > 0, a message with log time t is sent at wall time start + (t - t_first) / X;
at X = 0 as fast as possible. A subscriber that falls more than QUEUE_DEPTH messages behind on
a topic loses the oldest (keep-last history), so pick a rate the subscribers can follow (the
recorder takes about 8000 messages/s). At the end the player waits until every subscriber has
acknowledged everything (reliable QoS) before it leaves the graph. Acknowledgements between
processes arrive with Fast DDS's heartbeat, about every 3 s, which is why they are not used for
pacing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..errors import BagError
from ..interface import topics
from .definitions import type_description_hash
from .reader import BagReader

DEFAULT_EXCLUDED = (topics.CLOCK, topics.STEP_ACK)
"""Recorded topics not played unless asked for (sim time on /clock is always played, see above;
the lockstep acks belong to the live graph)."""
ACK_TIMEOUT_S = 10.0
"""Longest wait for the final acknowledgements, wall s."""
POLL_S = 0.01


@dataclass
class PlayReport:
    """What was played."""

    counts: dict[str, int] = field(default_factory=dict)  # messages per topic
    clock_ticks: int = 0  # /clock messages published
    first_ns: int | None = None  # sim time of the first and last message
    last_ns: int | None = None
    unmatched: list[str] = field(default_factory=list)  # topics without a subscriber at start
    unacknowledged: list[str] = field(default_factory=list)  # topics whose last acks timed out


def choose_topics(reader: BagReader, requested: list[str] | None) -> list[str]:
    """Topics to play: REQUESTED (each must be recorded) or all recorded but DEFAULT_EXCLUDED.

    /clock in REQUESTED is accepted and means nothing extra (sim time is always published).
    Raises ValueError naming the accepted topics.
    """
    recorded = [t for t, info in reader.topics.items() if info.message_count]
    if requested is None:
        return [t for t in recorded if t not in DEFAULT_EXCLUDED]
    unknown = [t for t in requested if t not in recorded]
    if unknown:
        raise ValueError(
            f"{', '.join(unknown)} not recorded in {reader.path}; accepted is a "
            f"comma-separated list of {', '.join(recorded) or '(no topic has messages)'}"
        )
    return [t for t in dict.fromkeys(requested) if t != topics.CLOCK]


def check_definitions(reader: BagReader, chosen: list[str]) -> None:
    """BagError if a topic to play was recorded with another definition of its type than the
    installed one (its CDR would not fit the publisher's type)."""
    for topic in chosen + [topics.CLOCK]:
        info = reader.topics.get(topic)
        if info is None or not info.type_description_hash:
            continue
        installed = type_description_hash(info.type)
        if info.type_description_hash != installed:
            raise BagError(
                f"{reader.path}: {topic} was recorded with another definition of "
                f"{info.type} ({info.type_description_hash}, installed {installed}); "
                "accepted is a recording made with the installed messages"
            )


def play(
    reader: BagReader,
    chosen: list[str],
    rate: float,
    wait_s: float,
    progress=None,
    domain_id: int | None = None,
) -> PlayReport:
    """Publish CHOSEN topics of READER at RATE x real time (0: as fast as possible), in ROS
    domain DOMAIN_ID (None: $ROS_DOMAIN_ID). The caller holds the domain's lock (graph.domains).

    Waits up to WAIT_S wall seconds for every publisher (and /clock) to match a subscriber
    before starting; topics still unmatched then are listed in the report and played anyway.
    PROGRESS, if given, is called with (messages published, messages total).
    """
    import rclpy
    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock

    from ..interface.messages import message_class
    from ..nodes.lockstep import qos_for

    report = PlayReport(counts={t: 0 for t in chosen})
    total = sum(reader.topics[t].message_count for t in chosen)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("siad_play", context=context)
        clock_pub = node.create_publisher(Clock, topics.CLOCK, qos_for(topics.CLOCK))
        pubs = {t: node.create_publisher(message_class(reader.topics[t].type), t, qos_for(t)) for t in chosen}
        everyone = {**pubs, topics.CLOCK: clock_pub}
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in everyone.values()):
            time.sleep(POLL_S)
        report.unmatched = sorted(t for t, p in everyone.items() if p.get_subscription_count() == 0)
        ack = Duration(seconds=ACK_TIMEOUT_S)
        clock = reader.topics.get(topics.CLOCK)
        recorded_clock = clock is not None and clock.message_count > 0
        start_wall = time.monotonic()
        last_tick = -1
        done = 0
        for message in reader.messages(chosen + [topics.CLOCK] if recorded_clock else chosen):
            if report.first_ns is None:
                report.first_ns = message.log_time
            if rate > 0.0:
                delay = start_wall + (message.log_time - report.first_ns) / 1e9 / rate - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
            report.last_ns = message.log_time
            if message.topic == topics.CLOCK:
                clock_pub.publish(message.data)
                report.clock_ticks += 1
                continue
            if not recorded_clock and message.log_time > last_tick:
                tick = Clock()
                tick.clock.sec, tick.clock.nanosec = divmod(message.log_time, 1_000_000_000)
                clock_pub.publish(tick)
                last_tick = message.log_time
                report.clock_ticks += 1
            pubs[message.topic].publish(message.data)
            report.counts[message.topic] += 1
            done += 1
            if progress is not None:
                progress(done, total)
        report.unacknowledged = sorted(
            t for t, p in everyone.items() if p.get_subscription_count() and not p.wait_for_all_acked(ack)
        )
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return report
