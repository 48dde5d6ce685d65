"""Reading Rerun recordings and bags back in tests (tests/integration, tests/ros).

bag_pitch reads a bag with rosbags' own reader, independently of siad-sim's; rrd_series and
rrd_texts read an .rrd with rerun.chunk.RrdReader.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from siad_sim_nodes.interface import topics as T
from siad_sim_nodes.visualization import series as S

RERUN = [str(Path(sys.executable).with_name("rerun"))]
"""The rerun CLI of the installed rerun-sdk."""


def bag_pitch(path):
    """(stamps ns, alpha_deg, envelope_deg) of /attitude/pitch, read with rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader

    stamps, alpha, envelope = [], [], []
    with AnyReader([Path(path)]) as reader:
        connections = [c for c in reader.connections if c.topic == T.PITCH]
        for connection, _t, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            stamps.append(msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec)
            alpha.append(msg.alpha_deg)
            envelope.append(msg.alpha_envelope_deg)
    return np.array(stamps, dtype=np.int64), np.array(alpha), np.array(envelope)


def rrd_series(path, entity, instance=0):
    """(times ns on sim_time, values of one instance) of a scalar entity in an .rrd, by time."""
    times, values = [], []
    for chunk in _reader(str(path)).stream().filter(content=entity, is_static=False).to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        times += batch.column(S.TIMELINE).cast("int64").to_pylist()
        values += [v[instance] for v in batch.column("Scalars:scalars").to_pylist()]
    order = np.argsort(times, kind="stable")
    return np.asarray(times, dtype=np.int64)[order], np.asarray(values, dtype=float)[order]


def rrd_texts(path, entity=S.EVENT_LOG):
    out = []
    for chunk in _reader(str(path)).stream().filter(content=entity, is_static=False).to_chunks():
        batch = chunk.to_record_batch()
        out += [
            (t, text[0], level[0])
            for t, text, level in zip(
                batch.column(S.TIMELINE).cast("int64").to_pylist(),
                batch.column("TextLog:text").to_pylist(),
                batch.column("TextLog:level").to_pylist(),
            )
        ]
    return sorted(out)


def _reader(path):
    from rerun.chunk import RrdReader

    return RrdReader(path)
