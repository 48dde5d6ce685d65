#!/usr/bin/env python3
"""Smoke check of the ROS 2 installation (not a test; run by hand after tools/setup.sh).

    python3 tools/smoke_ros.py

Starts, through tools/env.sh, one process publishing siad_msgs/msg/TrajectoryState and one
subscribing (typed and raw=True subscriptions) over Fast DDS, with its own ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; once with the SingleThreadedExecutor and once with
rclpy.experimental.EventsExecutor in the subscriber. Exits non-zero on any failure.
"""

import os
import random
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOPIC = "/smoke/trajectory"
COUNT = 5


def make_msg(i):
    from siad_msgs.msg import TrajectoryState

    m = TrajectoryState()
    m.stamp.sec = i
    m.step = i
    m.time = 0.5 * i
    m.mach = 2.5 - 0.1 * i
    m.altitude = 1.0e4 + i
    return m


def pub():
    import rclpy
    from siad_msgs.msg import TrajectoryState

    with rclpy.init():
        node = rclpy.create_node("smoke_pub")
        qos = rclpy.qos.QoSProfile(depth=100, reliability=rclpy.qos.ReliabilityPolicy.RELIABLE)
        p = node.create_publisher(TrajectoryState, TOPIC, qos)
        deadline = time.monotonic() + 20
        while p.get_subscription_count() < 2:  # typed + raw subscription
            if time.monotonic() > deadline:
                sys.exit("pub: no subscriber")
            time.sleep(0.05)
        time.sleep(0.2)
        for i in range(1, COUNT + 1):
            p.publish(make_msg(i))
        # stay alive until the subscriber has gone (reliable delivery needs the writer)
        while p.get_subscription_count() > 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        node.destroy_node()
    print("pub: ok")


def sub(executor_kind):
    import rclpy
    from rclpy.serialization import deserialize_message
    from siad_msgs.msg import TrajectoryState

    typed, raw = [], []
    with rclpy.init():
        node = rclpy.create_node("smoke_sub")
        qos = rclpy.qos.QoSProfile(depth=100, reliability=rclpy.qos.ReliabilityPolicy.RELIABLE)
        node.create_subscription(TrajectoryState, TOPIC, typed.append, qos)
        node.create_subscription(TrajectoryState, TOPIC, raw.append, qos, raw=True)
        if executor_kind == "events":
            from rclpy.experimental import EventsExecutor

            ex = EventsExecutor()
        else:
            ex = rclpy.executors.SingleThreadedExecutor()
        ex.add_node(node)
        deadline = time.monotonic() + 20
        while (len(typed) < COUNT or len(raw) < COUNT) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown()
        node.destroy_node()
    assert len(typed) == COUNT and len(raw) == COUNT, (len(typed), len(raw))
    assert [m.step for m in typed] == list(range(1, COUNT + 1))
    assert all(isinstance(b, bytes) for b in raw), type(raw[0])
    back = deserialize_message(raw[-1], TrajectoryState)
    assert back == typed[-1] == make_msg(COUNT), (back, typed[-1])
    print(
        f"sub[{executor_kind}]: ok: {COUNT} typed + {COUNT} raw ({len(raw[0])} bytes each)"
        f", type {type(raw[0]).__name__}"
    )


def main():
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(random.randint(100, 200)), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env_sh = os.path.join(ROOT, "tools", "env.sh")
    py = os.path.join(ROOT, ".venv", "bin", "python")
    ok = True
    for kind in ("single", "events"):
        t0 = time.monotonic()
        s = subprocess.Popen([env_sh, py, __file__, "sub", kind], env=env)
        p = subprocess.Popen([env_sh, py, __file__, "pub"], env=env)
        rc = (s.wait(timeout=60), p.wait(timeout=60))
        print(f"smoke[{kind}]: exit codes sub/pub {rc}, {time.monotonic() - t0:.1f} s")
        ok &= rc == (0, 0)
    print("SMOKE OK" if ok else "SMOKE FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "pub":
        pub()
    elif len(sys.argv) > 1 and sys.argv[1] == "sub":
        sub(sys.argv[2])
    else:
        sys.exit(main())
