"""Rerun bridge node: streams a run live to a Rerun viewer (`siad-sim run --rerun [ADDR|spawn]`).

It subscribes to the plotted topics (/attitude/pitch, /sensors/air_data, /trajectory/state,
/aero/coefficients, /deploy/command, /deploy/status, /vehicle/events) with the project's QoS
(reliable, deep; transient local for the latched command and event topics) and logs them with
`visualization.live.LiveRerunLogger`: the same entities, styles and blueprint as
`siad-sim replay`, on the `sim_time` timeline (message stamps). It is NOT a lockstep
participant: it never acknowledges steps, so a slow or absent viewer cannot stall the run,
and the recorder keeps recording independently.

Start it as its own process, before sim time starts:

    python -m siad_sim_nodes.nodes.rerun_bridge --ros-args -p viewer:=spawn
    python -m siad_sim_nodes.nodes.rerun_bridge --ros-args -p viewer:=127.0.0.1:9876 -p rrd:=/tmp/live.rrd

Parameters:
    viewer (string, "spawn")      "spawn" (native viewer on a free port; needs a display, else a
                                  warning and no viewer), PORT, HOST:PORT,
                                  rerun+http://HOST:PORT/proxy, or "none"
    rrd (string, "")              also save the live stream to this .rrd file
    alpha_limit_deg (double, 10)  the +-limit lines on the alpha plot
    recording_id (string, "")     Rerun recording id (default: a new random one)
    recording_name (string, "")   Rerun recording name shown in the viewer
    flush_period_s (double, 0.2)  wall time between batches sent to the viewer
    stats_file (string, "")       keep {"node", "pid", "received": {topic: n}, "rows_sent", "closed"}
                                  here (written once subscribed, at every flush that saw new
                                  messages, and at exit)

Exit status: 0 on shutdown (SIGINT/SIGTERM), 2 on a bad parameter, 1 on an unexpected failure.
"""

from __future__ import annotations

import json
import os
import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..interface import topics
from ..interface.messages import message_class
from .lockstep import ParameterError, declare, finite, qos_for

NODE_NAME = "siad_rerun_bridge"


class RerunBridgeNode(Node):
    """Subscribes to the plotted topics and streams them to Rerun (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        from ..visualization.live import LiveRerunLogger
        from ..visualization.replay import grpc_url

        viewer = declare(self, "viewer", "spawn")
        if viewer.strip().lower() not in ("spawn", "none", ""):
            try:
                grpc_url(viewer)
            except ValueError as exc:
                raise ParameterError(f"node {self.get_name()}: parameter viewer={viewer!r}: {exc}") from None
        rrd = declare(self, "rrd", "")
        limit = declare(
            self,
            "alpha_limit_deg",
            10.0,
            lambda v: isinstance(v, float) and 0.0 < v < 90.0,
            "a number of degrees in (0, 90), e.g. 10.0",
        )
        recording_id = declare(self, "recording_id", "")
        recording_name = declare(self, "recording_name", "")
        period = declare(self, "flush_period_s", 0.2, finite(0.01, 10.0), "a wall time in [0.01, 10] s")
        self.stats_file = declare(self, "stats_file", "")
        self.live = LiveRerunLogger(
            viewer,
            rrd=rrd or None,
            alpha_limit_deg=limit,
            recording_id=recording_id or None,
            recording_name=recording_name or None,
            flush_period=period,
        )
        self.received = dict.fromkeys(self.live.topics, 0)
        self._stats_written = -1
        self._subscriptions_by_topic = {}
        for topic in self.live.topics:
            self._subscriptions_by_topic[topic] = self.create_subscription(
                message_class(topics.TYPES[topic]),
                topic,
                self._callback(topic),
                qos_for(topic, subscriber=True),
            )
        # flush on the wall clock too, so that the viewer is current when the run pauses or ends
        self.create_timer(period, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.write_stats()  # exists from here on: the bridge is subscribed
        log = (
            self.get_logger().warning
            if self.live.destination.startswith("no viewer")
            else self.get_logger().info
        )
        log(f"streaming to {self.live.destination}")

    def _callback(self, topic):
        def on_message(msg):
            self.received[topic] += 1
            self.live.add(topic, msg)

        return on_message

    def _tick(self):
        self.live.flush()
        total = sum(self.received.values())
        if total != self._stats_written:
            self.write_stats()
            self._stats_written = total

    def write_stats(self) -> None:
        if not self.stats_file:
            return
        os.makedirs(os.path.dirname(self.stats_file) or ".", exist_ok=True)
        tmp = self.stats_file + ".tmp"
        with open(tmp, "w") as handle:
            json.dump(
                {
                    "node": self.get_name(),
                    "pid": os.getpid(),
                    "received": self.received,
                    "rows_sent": self.live.rows_sent,
                    "closed": self.live.closed,
                },
                handle,
            )
        os.replace(tmp, self.stats_file)

    def close(self) -> None:
        self.live.close()
        self.write_stats()


def main(args=None) -> int:
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    # Our own SIGINT/SIGTERM handlers only set a flag: a signal at any moment (even during
    # start-up) ends the loop below, and the Rerun stream is always flushed and closed.
    stop = []
    previous = {
        s: signal.signal(s, lambda signum, frame: stop.append(signum))
        for s in (signal.SIGINT, signal.SIGTERM)
    }
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    status = 0
    try:
        node = RerunBridgeNode()
        executor = EventsExecutor()  # ~20x cheaper per message than the SingleThreadedExecutor
        executor.add_node(node)
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except ParameterError as exc:
        sys.stderr.write(f"{exc}\n")
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 0
    except Exception as exc:
        if os.environ.get("SIAD_SIM_DEBUG"):
            raise
        sys.stderr.write(f"siad-sim node fault in {NODE_NAME}: {type(exc).__name__}: {exc}\n")
        status = 1
    finally:
        if node is not None:
            try:
                node.close()
            except Exception as exc:
                sys.stderr.write(f"{NODE_NAME}: closing the Rerun stream failed: {exc}\n")
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return status


if __name__ == "__main__":
    sys.exit(main())
