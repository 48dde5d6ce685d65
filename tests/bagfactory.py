"""Test helper: rosbag2 recordings (metadata.yaml + .mcap, cdr, ros2msg schemas) of realistic runs.

The recorder writes the real thing; this helper writes the same layout with `rosbags` so that
the replay and visualization tests do not depend on a full node-graph run. The histories come
from the physics core (`run_case`), published the way the node graph publishes them: every
lockstep step stamps its messages with sim time; the sensed air data are the truth plus seeded
noise, one step of latency and validity flags; the deploy logic's status, command and the
vehicle events follow the core's deploy time, inflation and alpha-limit crossing.

    from bagfactory import write_run_bag
    run = write_run_bag(tmp_path / "bag")   # FixtureRun: path, expected counts and values

Also: `write_foreign_bag` (a bag of another project), `write_truncated_bag` (MCAP cut short),
`write_synthetic_run` (a short synthetic run written by the recorder's own BagWriter, for the
recording tests: values are functions of the step, so a test can say what each message holds)
and `siad_sim` (the command line in-process, with its exit status and output).
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.typesys.base import Nodetype

ROOT = Path(__file__).resolve().parents[1]
MSG_DIRS = (ROOT / "ros_ws" / "install" / "siad_msgs" / "share" / "siad_msgs" / "msg", ROOT / "msgs" / "msg")
SIAD_TYPES = (
    "AeroCoefficients",
    "AirData",
    "DeployCommand",
    "DeployLogicStatus",
    "PitchState",
    "RecorderStatus",
    "StepAck",
    "TrajectoryState",
    "VehicleEvent",
)

# constants of the messages (msgs/msg/*.msg)
CONFIG_AEROSHELL, CONFIG_INFLATING, CONFIG_SIAD = 0, 1, 2
SIAD_DEPLOY, PARACHUTE_DEPLOY = 1, 2
SIAD_INFLATION_START, SIAD_INFLATED, PARACHUTE_DEPLOYED, RUN_END, ALPHA_LIMIT_EXCEEDED = 1, 2, 3, 4, 5


def siad_typestore():
    """A rosbags typestore with ROS 2 Kilted's types plus siad_msgs from the .msg files."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    folder = next((d for d in MSG_DIRS if (d / "PitchState.msg").is_file()), None)
    if folder is None:
        raise FileNotFoundError(f"no siad_msgs .msg files in {[str(d) for d in MSG_DIRS]}")
    types = {}
    for name in SIAD_TYPES:
        types.update(get_types_from_msg((folder / f"{name}.msg").read_text(), f"siad_msgs/msg/{name}"))
    store.register(types)
    return store


@dataclass
class FixtureRun:
    """What a fixture bag holds, for assertions."""

    path: Path
    counts: dict = field(default_factory=dict)  # topic -> messages written
    pitch_stamp_ns: np.ndarray | None = None  # stamps of /attitude/pitch, ns of sim time
    alpha_deg: np.ndarray | None = None  # PitchState.alpha_deg as written
    alpha_envelope_deg: np.ndarray | None = None
    deploy_time: float | None = None  # s
    time_alpha_limit: float | None = None  # s
    events: list = field(default_factory=list)  # (sim_time, event constant) of /vehicle/events

    @property
    def mcap(self) -> Path:
        return next(self.path.glob("*.mcap"))


_BASE_DEFAULTS = {"bool": False, "string": "", "float32": 0.0, "float64": 0.0}
_NUMPY = {
    "float32": np.float32,
    "float64": np.float64,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
}


def _default(store, node):
    """Zero value of a rosbags field definition node."""
    kind, detail = node
    kind = getattr(kind, "name", str(kind))
    if kind == "BASE":
        return _BASE_DEFAULTS.get(detail[0], 0)
    if kind == "NAME":
        return make(store, detail)
    element, size = detail  # ARRAY (fixed size) or SEQUENCE (size 0 = empty)
    count = size if kind == "ARRAY" else 0
    if getattr(element[0], "name", "") == "BASE" and element[1][0] in _NUMPY:
        return np.zeros(count, dtype=_NUMPY[element[1][0]])
    return [_default(store, element) for _ in range(count)]


def make(store, typename: str, **values):
    """A message of `typename` with `values`; fields not given get zero defaults (so the fixture
    keeps working when a message gains a field), values for fields the type lacks are dropped."""
    _consts, fields = store.fielddefs[typename]
    kwargs = {name: values[name] if name in values else _default(store, node) for name, node in fields}
    return store.types[typename](**kwargs)


def state_value(store, typename: str, name: str):
    """A deploy-logic state for the `state` field of typename: the name if the field is a string,
    else the value of DeployLogicStatus.STATE_<name>."""
    fields = dict(store.fielddefs[typename][1])
    if fields["state"][1][0] == "string":
        return name
    consts = {c[0]: c[2] for c in store.fielddefs["siad_msgs/msg/DeployLogicStatus"][0]}
    return consts[f"STATE_{name}"]


def _stamp(store, t_ns: int):
    return make(
        store,
        "builtin_interfaces/msg/Time",
        sec=int(t_ns // 1_000_000_000),
        nanosec=int(t_ns % 1_000_000_000),
    )


def write_run_bag(
    path,
    siad: str | None = "isotensoid",
    *,
    seed: int = 0,
    t_end: float | None = None,
    result=None,
    include_clock: bool = True,
) -> FixtureRun:
    """Write a rosbag2 folder at `path` (must not exist) holding one run of the core.

    t_end (s) cuts the run short (faster tests); result reuses a CaseResult.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from siad_sim_nodes.core import CaseConfig, run_case
    from siad_sim_nodes.core.damping import PitchDampingModel
    from siad_sim_nodes.interface import topics as T

    path = Path(path)
    r = result if result is not None else run_case(CaseConfig(siad=siad))
    store = siad_typestore()
    rng = np.random.default_rng(seed)

    tr, aero = r.trajectory, r.trajectory.aero
    time = np.asarray(r.time, dtype=float)
    n = len(time) if t_end is None else int(np.searchsorted(time, t_end, side="right"))
    stamps = np.round(time[:n] * 1e9).astype(np.int64)
    alpha_deg = np.asarray(r.alpha_deg[:n], dtype=float)
    alpha_rad = np.radians(alpha_deg)
    alpha_dot = np.asarray(r.pitch.alpha_dot[:n], dtype=float)
    envelope_deg = np.asarray(r.alpha_envelope_deg[:n], dtype=float)
    step_deg = PitchDampingModel().alpha_step_deg
    grid_index = np.minimum(np.abs(alpha_deg) / step_deg, aero.cmq_slice.shape[1] - 1)
    lo = np.minimum(grid_index.astype(int), aero.cmq_slice.shape[1] - 2)
    u = grid_index - lo
    rows = np.arange(n)
    cmq = (1 - u) * aero.cmq_slice[rows, lo] + u * aero.cmq_slice[rows, lo + 1]
    siad_name = r.config.siad or "none"
    deploy_time = tr.deploy_time
    deploy_k = None if deploy_time is None else int(np.argmin(np.abs(time[:n] - deploy_time)))
    if deploy_k is not None and abs(time[deploy_k] - deploy_time) > 1e-9:
        deploy_k = None
    inflated = np.flatnonzero(np.asarray(aero.inflation_fraction[:n]) >= 1.0)
    inflated_k = int(inflated[0]) if len(inflated) and deploy_k is not None else None
    limit_time = (
        r.time_alpha_limit if r.time_alpha_limit is not None and r.time_alpha_limit <= time[n - 1] else None
    )
    limit_k = None if limit_time is None else int(np.searchsorted(time[:n], limit_time, side="left"))

    # sensed air data: one step of latency, seeded noise, sensor range and a short dropout
    mach_noise = rng.normal(0.0, 0.004, n)
    alpha_noise_deg = rng.normal(0.0, 0.15, n)
    dropout = (time[:n] >= 15.0) & (time[:n] < 15.05)

    run = FixtureRun(
        path=path, deploy_time=deploy_time if deploy_k is not None else None, time_alpha_limit=limit_time
    )
    if path.exists():
        raise FileExistsError(path)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {
            topic: writer.add_connection(topic, T.TYPES[topic], typestore=store)
            for topic in (
                T.CLOCK,
                T.TRAJECTORY,
                T.AERO,
                T.PITCH,
                T.AIR_DATA,
                T.DEPLOY_STATUS,
                T.DEPLOY_COMMAND,
                T.VEHICLE_EVENTS,
            )
            if topic != T.CLOCK or include_clock
        }
        counts = dict.fromkeys(conns, 0)

        def put(topic, t_ns, msg):
            writer.write(conns[topic], int(t_ns), store.serialize_cdr(msg, T.TYPES[topic]))
            counts[topic] += 1

        events = []  # (step, exact time, constant, detail)
        if deploy_k is not None:
            events.append((deploy_k, deploy_time, SIAD_INFLATION_START, f"{siad_name} inflation started"))
        if inflated_k is not None:
            events.append((inflated_k, time[inflated_k], SIAD_INFLATED, f"{siad_name} fully inflated"))
        if limit_k is not None:
            events.append(
                (
                    limit_k,
                    limit_time,
                    ALPHA_LIMIT_EXCEEDED,
                    f"|alpha| reached {r.config.alpha_limit_deg:g} deg",
                )
            )
        events.append((n - 1, time[n - 1], RUN_END, f"end of run ({tr.end_reason})"))
        events_at = {}
        for item in events:
            events_at.setdefault(item[0], []).append(item)

        state = "CRUISE"
        arm_k = int(np.searchsorted(time[:n], 3.4))  # the logic arms the SIAD trigger at t = 3.4 s
        siad_t = math.nan
        for k in range(n):
            t_ns = stamps[k]
            stamp = _stamp(store, t_ns)
            if include_clock:
                put(T.CLOCK, t_ns, make(store, "rosgraph_msgs/msg/Clock", clock=stamp))
            put(
                T.TRAJECTORY,
                t_ns,
                make(
                    store,
                    "siad_msgs/msg/TrajectoryState",
                    stamp=stamp,
                    step=k,
                    time=float(time[k]),
                    mach=float(tr.mach[k]),
                    velocity=float(tr.velocity[k]),
                    altitude=float(tr.altitude[k]),
                    flight_path_angle=float(tr.flight_path_angle[k]),
                    density=float(tr.density[k]),
                    dynamic_pressure=float(tr.dynamic_pressure[k]),
                    speed_of_sound=float(tr.speed_of_sound[k]),
                ),
            )
            put(
                T.AERO,
                t_ns,
                make(
                    store,
                    "siad_msgs/msg/AeroCoefficients",
                    stamp=stamp,
                    step=k,
                    configuration=int(aero.configuration[k]),
                    siad_type=siad_name,
                    inflation_fraction=float(aero.inflation_fraction[k]),
                    cd=float(aero.cd[k]),
                    cl_alpha=float(aero.cl_alpha[k]),
                    cm_alpha=float(aero.cm_alpha[k]),
                    cmq=float(cmq[k]),
                    reference_diameter=float(aero.reference_diameter[k]),
                    reference_area=float(aero.reference_area[k]),
                    mass=float(aero.mass[k]),
                    iyy=float(aero.iyy[k]),
                    damping_alpha_step=math.radians(step_deg),
                    parachute_deployed=False,
                    parachute_time=math.nan,
                    siad_deploy_time=deploy_time if deploy_k is not None and k >= deploy_k else math.nan,
                    damping_cmq=np.ascontiguousarray(aero.cmq_slice[k], dtype=np.float64),
                ),
            )
            put(
                T.PITCH,
                t_ns,
                make(
                    store,
                    "siad_msgs/msg/PitchState",
                    stamp=stamp,
                    step=k,
                    alpha=float(alpha_rad[k]),
                    alpha_dot=float(alpha_dot[k]),
                    alpha_deg=float(alpha_deg[k]),
                    alpha_envelope=math.radians(envelope_deg[k]),
                    alpha_envelope_deg=float(envelope_deg[k]),
                ),
            )
            j = max(k - 1, 0)  # latency: the sample taken one step ago arrives now
            sensed_mach = float(tr.mach[j] * (1.0 + mach_noise[j]))
            sensed_alpha_deg = float(alpha_deg[j] + alpha_noise_deg[j])
            alpha_valid = bool(abs(alpha_deg[j]) < 40.0 and not dropout[j])
            put(
                T.AIR_DATA,
                t_ns,
                make(
                    store,
                    "siad_msgs/msg/AirData",
                    stamp=stamp,
                    step=k,
                    next_step=k + 1,
                    mach=sensed_mach,
                    mach_valid=bool(not dropout[j]),
                    alpha=math.radians(sensed_alpha_deg),
                    alpha_valid=alpha_valid,
                    alpha_deg=sensed_alpha_deg,
                    sample_time=float(time[j]),
                ),
            )
            if k == arm_k:
                state = "SIAD_ARMED"
            if k == deploy_k:
                state = "SIAD_DEPLOYED"
                siad_t = float(time[k])
                put(
                    T.DEPLOY_COMMAND,
                    t_ns,
                    make(
                        store,
                        "siad_msgs/msg/DeployCommand",
                        stamp=stamp,
                        step=k,
                        command=SIAD_DEPLOY,
                        reason=f"sensed Mach {sensed_mach:.3f} <= deploy Mach {r.config.deploy_mach:g}",
                        state=state_value(store, "siad_msgs/msg/DeployCommand", state),
                        sensed_mach=sensed_mach,
                        sensed_alpha=math.radians(sensed_alpha_deg),
                        sensed_alpha_envelope=math.radians(envelope_deg[j]),
                        sim_time=float(time[k]),
                    ),
                )
            put(
                T.DEPLOY_STATUS,
                t_ns,
                make(
                    store,
                    "siad_msgs/msg/DeployLogicStatus",
                    stamp=stamp,
                    step=k,
                    next_step=k + 1,
                    commands_issued=0 if math.isnan(siad_t) else 1,
                    state=state_value(store, "siad_msgs/msg/DeployLogicStatus", state),
                    sensed_mach=sensed_mach,
                    sensed_alpha_envelope=math.radians(envelope_deg[j]),
                    input_stale=bool(dropout[j]),
                    siad_commanded=not math.isnan(siad_t),
                    parachute_commanded=False,
                    siad_command_time=siad_t,
                    parachute_command_time=math.nan,
                    fault="air data dropout" if dropout[j] else "",
                ),
            )
            for _, t_event, constant, detail in events_at.get(k, ()):
                put(
                    T.VEHICLE_EVENTS,
                    t_ns,
                    make(
                        store,
                        "siad_msgs/msg/VehicleEvent",
                        stamp=stamp,
                        step=k,
                        event=constant,
                        detail=detail,
                        sim_time=float(t_event),
                        true_mach=float(np.interp(t_event, time[:n], tr.mach[:n])),
                        sensed_mach=sensed_mach if constant != RUN_END else math.nan,
                        alpha=float(np.interp(t_event, time[:n], alpha_rad)),
                    ),
                )
                run.events.append((float(t_event), constant))
    run.counts = {topic: c for topic, c in counts.items()}
    run.pitch_stamp_ns = stamps
    run.alpha_deg = alpha_deg
    run.alpha_envelope_deg = envelope_deg
    return run


def write_foreign_bag(path, *, pitch_topic_type: str | None = None) -> Path:
    """A rosbag2 folder of another project: std_msgs/String chatter and a pose.

    With pitch_topic_type (e.g. "std_msgs/msg/Float64") it also has an /attitude/pitch of that
    (wrong) type.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    ty = store.types
    path = Path(path)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        pose = writer.add_connection("/pose", "geometry_msgs/msg/Point", typestore=store)
        pitch = (
            writer.add_connection("/attitude/pitch", pitch_topic_type, typestore=store)
            if pitch_topic_type
            else None
        )
        for k in range(50):
            t_ns = k * 10_000_000
            writer.write(
                chatter,
                t_ns,
                store.serialize_cdr(ty["std_msgs/msg/String"](data=f"hello {k}"), "std_msgs/msg/String"),
            )
            writer.write(
                pose,
                t_ns,
                store.serialize_cdr(
                    ty["geometry_msgs/msg/Point"](x=k, y=0.0, z=1.0), "geometry_msgs/msg/Point"
                ),
            )
            if pitch is not None:
                writer.write(
                    pitch, t_ns, store.serialize_cdr(ty[pitch_topic_type](data=0.1 * k), pitch_topic_type)
                )
    return path


def write_truncated_bag(source: Path, path, *, keep_fraction: float = 0.5) -> Path:
    """Copy the rosbag2 folder `source` to `path` with its .mcap cut to keep_fraction of its bytes
    (what a recorder killed mid-write leaves: no summary, no footer)."""
    path = Path(path)
    shutil.copytree(source, path)
    mcap = next(path.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * keep_fraction)])
    return path


# --- synthetic runs through the recorder's own writer ----------------------------------------------

STEP_NS = 10_000_000  # 0.01 s of sim time per step


def recorded_typestore():
    """A rosbags typestore of every recorded type, built from the installed definitions."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from siad_sim_nodes.interface import topics
    from siad_sim_nodes.recording import message_definition

    typestore = get_typestore(Stores.EMPTY)
    for type_name in set(topics.TYPES.values()):
        typestore.register(get_types_from_msg(message_definition(type_name), type_name))
    return typestore


def synthetic_message(store, type_name, **values):
    """A rosbags message of TYPE_NAME: VALUES, zero defaults for every other field."""
    fields = {}
    for name, (node, detail) in store.fielddefs[type_name][1]:
        if name in values:
            fields[name] = values[name]
        elif node == Nodetype.NAME:
            fields[name] = synthetic_message(store, detail)
        elif node == Nodetype.BASE:
            fields[name] = "" if detail[0] == "string" else False if detail[0] == "bool" else 0
        else:
            fields[name] = np.array([], dtype=np.float64)
    return store.types[type_name](**fields)


def synthetic_cdr(store, type_name, stamp_ns, **values):
    """CDR bytes of a message whose leading Time is STAMP_NS."""
    from siad_sim_nodes.interface import topics

    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    time = synthetic_message(store, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
    key = "clock" if type_name == topics.TYPES[topics.CLOCK] else "stamp"
    return bytes(store.serialize_cdr(synthetic_message(store, type_name, **{key: time}, **values), type_name))


def alpha_of(step):
    return 0.1 * math.sin(0.05 * step)


def write_synthetic_run(
    folder,
    store,
    steps=200,
    *,
    alpha=alpha_of,
    events=((50, 1), (120, 2)),
    event_time_shift=0.0,
    commands=((40, 1),),
    flush_every=None,
):
    """A synthetic run with BagWriter: /clock, pitch, aero (damping array), events, commands.

    Returns {topic: count}. FLUSH_EVERY: flush a chunk every that many steps.
    """
    from siad_sim_nodes.interface import topics
    from siad_sim_nodes.recording import BagWriter

    writer = BagWriter(folder)
    for topic in (topics.CLOCK, topics.AERO, topics.PITCH, topics.VEHICLE_EVENTS, topics.DEPLOY_COMMAND):
        writer.declare_topic(topic, topics.TYPES[topic])
    for step in range(1, steps + 1):
        t = step * STEP_NS
        writer.write(topics.CLOCK, t, t, synthetic_cdr(store, topics.TYPES[topics.CLOCK], t))
        writer.write(
            topics.AERO,
            t,
            t,
            synthetic_cdr(
                store,
                topics.TYPES[topics.AERO],
                t,
                step=step,
                siad_type="isotensoid",
                cmq=-0.01 * step,
                damping_cmq=np.arange(step % 4, dtype=np.float64),
            ),
        )
        writer.write(
            topics.PITCH,
            t,
            t,
            synthetic_cdr(store, topics.TYPES[topics.PITCH], t, step=step, alpha=alpha(step)),
        )
        for at, kind in events:
            if at == step:
                writer.write(
                    topics.VEHICLE_EVENTS,
                    t,
                    t,
                    synthetic_cdr(
                        store,
                        topics.TYPES[topics.VEHICLE_EVENTS],
                        t,
                        step=step,
                        event=kind,
                        detail=f"event {kind}",
                        sim_time=step * 0.01 + 0.004 + event_time_shift,
                        sensed_mach=math.nan,
                    ),
                )
        for at, command in commands:
            if at == step:
                writer.write(
                    topics.DEPLOY_COMMAND,
                    t,
                    t,
                    synthetic_cdr(
                        store,
                        topics.TYPES[topics.DEPLOY_COMMAND],
                        t,
                        step=step,
                        command=command,
                        reason="test",
                        sim_time=step * 0.01,
                    ),
                )
        if flush_every and step % flush_every == 0:
            writer.flush()
    counts = writer.counts
    writer.close()
    return counts


@dataclass
class CommandResult:
    """Exit status and output of one in-process `siad-sim` command."""

    returncode: int
    stdout: str
    stderr: str


def siad_sim(capsys, *args, check: bool = False) -> CommandResult:
    """`siad-sim ARGS...` in this process (siad_sim_nodes.cli.main), its output taken from CAPSYS.

    CHECK: fail unless the exit status is 0."""
    from siad_sim_nodes.cli import main

    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse errors
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    if check and code != 0:
        raise AssertionError(f"siad-sim {' '.join(map(str, args))} exited {code}:\n{out}\n{err}")
    return CommandResult(code, out, err)
