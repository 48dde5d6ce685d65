"""Per-step cost of every callback and publish of a traced graph run (issue 11 profiling).

    SIAD_SIM_TRACE=/tmp/trace .venv/bin/siad-sim run --out /tmp/traced --no-rrd
    .venv/bin/python tools/trace_steps.py /tmp/trace

Each LockstepNode writes TRACE/<node>.json, a list of (kind, label, start ns, end ns) spans
(kind: callback or publish; label: the topic) on CLOCK_MONOTONIC (perf_counter_ns), so the
spans of all processes share one time axis. A step is the time between two /clock publishes;
the first and last 200 steps (start-up, the end) are left out. A callback's span includes the
publishes made inside it.
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np

EDGE_STEPS = 200


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trace_dir", type=Path)
    args = parser.parse_args(argv)
    spans = []
    for path in sorted(args.trace_dir.glob("*.json")):
        node = path.stem.removeprefix("siad_")
        spans += [(start, end, node, kind, label) for kind, label, start, end in json.loads(path.read_text())]
    if not spans:
        parser.error(f"{args.trace_dir}: no trace files (run with SIAD_SIM_TRACE={args.trace_dir})")
    spans.sort()
    clock = [s[0] for s in spans if s[2] == "clock" and s[3] == "publish" and s[4] == "/clock"]
    if len(clock) <= 2 * EDGE_STEPS + 1:
        parser.error(f"{args.trace_dir}: {len(clock)} steps traced, need more than {2 * EDGE_STEPS + 1}")
    inner = np.diff(clock[EDGE_STEPS:-EDGE_STEPS]) / 1e3
    steps = len(inner)
    print(f"steps {len(clock)}; per step median {np.median(inner):.0f} us, mean {np.mean(inner):.0f} us")
    low, high = clock[EDGE_STEPS], clock[-EDGE_STEPS]
    busy: collections.Counter = collections.Counter()
    for start, end, node, kind, label in spans:
        if low <= start < high:
            busy[(node, kind, label)] += end - start
    for (node, kind, label), ns in busy.most_common():
        print(f"{node:>12} {kind:<9} {label:<22} {ns / 1e3 / steps:7.1f} us/step")
    per_node: collections.Counter = collections.Counter()
    for (node, kind, _label), ns in busy.items():
        if kind == "callback":
            per_node[node] += ns
    total = sum(per_node.values()) / 1e3 / steps
    print(
        "callbacks per node, us/step:",
        {k: round(v / 1e3 / steps) for k, v in per_node.items()},
        f"sum {total:.0f}",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
