"""Where the fields of each recorded message sit in its CDR bytes: the one place for that.

siad-sim reads a few fields straight from serialized messages without decoding them: the
clock takes lockstep acknowledgements (`step`, `next_step`) from data messages, the recorder
takes every message's stamp, the graph runner the truth by step, the run summary the alpha
history and the sensor replay the step of each recorded AirData. All of them use the layouts
below instead of writing `struct` formats of their own.

CDR as ROS 2 serializes it (XCDR1, OMG DDS-XTypes 1.3 sec. 7.4.3): a 4-byte encapsulation header
(byte 0 is 0, byte 1 is 1 for little and 0 for big endian), then the fields in declaration
order, each aligned to its own size counted from the end of the header. siad_msgs are laid out
so that no padding is needed (msgs/README.md); the offsets are computed with the alignment
rule anyway, so a layout stays right if a message changes.

A layout covers the fixed-size prefix of a message type: its fields up to the first one of
variable length (a string or a sequence), which ends the prefix. `tests/unit/test_layouts.py`
checks every layout against the message classes rosidl generated (field names and types in
order, the field after the prefix is variable-length) and reads back messages that rclpy
serialized.

Units are those of the .msg files; `builtin_interfaces/Time` fields appear as two fields,
NAME.sec (int32, s) and NAME.nanosec (uint32, ns).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from . import topics

ENCAPSULATION_BYTES = 4
"""Length of the CDR encapsulation header in front of the fields."""
TIME = "builtin_interfaces/Time"
_CDR_BIG_ENDIAN, _CDR_LITTLE_ENDIAN = 0, 1
_NS_PER_S = 1_000_000_000

_PRIMITIVES = {
    # ROS type: (struct code, size in bytes)
    "bool": ("?", 1),
    "byte": ("B", 1),
    "char": ("B", 1),
    "uint8": ("B", 1),
    "int8": ("b", 1),
    "uint16": ("H", 2),
    "int16": ("h", 2),
    "uint32": ("I", 4),
    "int32": ("i", 4),
    "float32": ("f", 4),
    "uint64": ("Q", 8),
    "int64": ("q", 8),
    "float64": ("d", 8),
}


class FieldReader:
    """Reads chosen fields of one layout from CDR bytes (see `Layout.reader`)."""

    __slots__ = ("type_name", "names", "_start", "_needed", "_little", "_big", "_order")

    def __init__(self, layout: Layout, names: Sequence[str]):
        if not names:
            raise ValueError("a FieldReader needs at least one field name")
        unknown = [n for n in names if n not in layout.offsets]
        if unknown:
            raise ValueError(
                f"{layout.type_name} has no fixed-offset field {', '.join(unknown)}; "
                f"accepted are {', '.join(layout.fields)}"
            )
        by_offset = sorted(dict.fromkeys(names), key=lambda n: layout.offsets[n])
        codes, position = [], layout.offsets[by_offset[0]]
        self._start = position
        for name in by_offset:
            gap = layout.offsets[name] - position
            codes.append(("x" * gap) + layout.codes[name])
            position = layout.offsets[name] + layout.sizes[name]
        self._needed = layout.size  # a message shorter than its fixed prefix is damaged, whatever is read
        self._little = struct.Struct("<" + "".join(codes))
        self._big = struct.Struct(">" + "".join(codes))
        self._order = tuple(by_offset.index(n) for n in names)
        self.type_name = layout.type_name
        self.names = tuple(names)

    def read(self, data: bytes | bytearray | memoryview) -> tuple:
        """The values of `names`, in that order; ValueError if DATA is shorter than the fixed
        prefix of its type or not plain CDR."""
        if len(data) < self._needed or data[0] != 0 or data[1] > _CDR_LITTLE_ENDIAN:
            raise ValueError(_refusal(data, self.type_name, self._needed))
        codec = self._little if data[1] == _CDR_LITTLE_ENDIAN else self._big
        values = codec.unpack_from(data, self._start)
        return tuple(values[i] for i in self._order)


class Layout:
    """The fixed-size prefix of one message type: field names, types and byte offsets.

    FIELDS are (name, ROS type) in declaration order, primitives and builtin_interfaces/Time
    only; `variable` names the field that ends the prefix (None: the prefix is the message).
    """

    def __init__(self, type_name: str, fields: Sequence[tuple[str, str]], variable: str | None = None):
        self.type_name = type_name
        self.variable = variable
        self.declared = tuple(fields)
        """(name, ROS type) as declared, Time fields not expanded."""
        self.offsets: dict[str, int] = {}
        """Field name -> offset of its first byte from the start of the CDR bytes (header included)."""
        self.codes: dict[str, str] = {}
        self.sizes: dict[str, int] = {}
        offset = 0  # relative to the end of the encapsulation header, where alignment counts
        for name, ros_type in fields:
            parts = (
                [(f"{name}.sec", "int32"), (f"{name}.nanosec", "uint32")]
                if ros_type == TIME
                else [(name, ros_type)]
            )
            for part, primitive in parts:
                code, size = _PRIMITIVES[primitive]
                offset += -offset % size
                self.offsets[part] = ENCAPSULATION_BYTES + offset
                self.codes[part], self.sizes[part] = code, size
                offset += size
        self.size = ENCAPSULATION_BYTES + offset
        """Bytes of a serialized message up to the end of the prefix (header included)."""
        self.fields = tuple(self.offsets)
        """Every readable field name, Time fields expanded (stamp.sec, stamp.nanosec)."""

    def reader(self, *names: str) -> FieldReader:
        """A reader of the fields NAMES (any order, any subset of `fields`)."""
        return FieldReader(self, names)

    def offset(self, name: str) -> int:
        """Offset of field NAME from the start of the CDR bytes, B."""
        return self.offsets[name]

    def __repr__(self) -> str:
        return f"Layout({self.type_name}, {len(self.fields)} fields, {self.size} B)"


def _refusal(data, type_name: str, needed: int) -> str:
    if len(data) >= 2 and (data[0] != 0 or data[1] > _CDR_LITTLE_ENDIAN):
        return (
            f"CDR encapsulation {bytes(data[:2]).hex()} is not accepted for {type_name}; "
            "accepted is plain CDR (0000 big or 0001 little endian)"
        )
    return f"CDR message of {len(data)} bytes is too short for {type_name} (needs {needed} bytes)"


CLOCK = Layout(topics.TYPES[topics.CLOCK], [("clock", TIME)])
TRAJECTORY_STATE = Layout(
    topics.TYPES[topics.TRAJECTORY],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("time", "float64"),
        ("mach", "float64"),
        ("velocity", "float64"),
        ("altitude", "float64"),
        ("flight_path_angle", "float64"),
        ("density", "float64"),
        ("dynamic_pressure", "float64"),
        ("speed_of_sound", "float64"),
        ("next_step", "uint64"),
    ],
)
AERO_COEFFICIENTS = Layout(
    topics.TYPES[topics.AERO],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("inflation_fraction", "float64"),
        ("cd", "float64"),
        ("cl_alpha", "float64"),
        ("cm_alpha", "float64"),
        ("cmq", "float64"),
        ("reference_diameter", "float64"),
        ("reference_area", "float64"),
        ("mass", "float64"),
        ("iyy", "float64"),
        ("parachute_time", "float64"),
        ("siad_deploy_time", "float64"),
        ("damping_alpha_step", "float64"),
        ("configuration", "uint32"),
    ],
    variable="damping_cmq",
)
PITCH_STATE = Layout(
    topics.TYPES[topics.PITCH],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("alpha", "float64"),
        ("alpha_dot", "float64"),
        ("alpha_deg", "float64"),
        ("alpha_envelope", "float64"),
        ("alpha_envelope_deg", "float64"),
    ],
)
AIR_DATA = Layout(
    topics.TYPES[topics.AIR_DATA],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("next_step", "uint64"),
        ("mach", "float64"),
        ("alpha", "float64"),
        ("alpha_deg", "float64"),
        ("sample_time", "float64"),
        ("mach_valid", "bool"),
        ("alpha_valid", "bool"),
    ],
)
DEPLOY_COMMAND = Layout(
    topics.TYPES[topics.DEPLOY_COMMAND],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("sensed_mach", "float64"),
        ("sensed_alpha", "float64"),
        ("sensed_alpha_envelope", "float64"),
        ("sim_time", "float64"),
    ],
    variable="reason",
)
DEPLOY_LOGIC_STATUS = Layout(
    topics.TYPES[topics.DEPLOY_STATUS],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("next_step", "uint64"),
        ("sensed_mach", "float64"),
        ("sensed_alpha_envelope", "float64"),
        ("siad_command_time", "float64"),
        ("parachute_command_time", "float64"),
        ("commands_issued", "uint32"),
    ],
    variable="fault",
)
VEHICLE_EVENT = Layout(
    topics.TYPES[topics.VEHICLE_EVENTS],
    [
        ("stamp", TIME),
        ("step", "uint64"),
        ("sim_time", "float64"),
        ("true_mach", "float64"),
        ("sensed_mach", "float64"),
        ("alpha", "float64"),
    ],
    variable="detail",
)
STEP_ACK = Layout(
    topics.TYPES[topics.STEP_ACK],
    [("stamp", TIME), ("step", "uint64"), ("next_step", "uint64")],
    variable="node",
)

LAYOUTS = {
    layout.type_name: layout
    for layout in (
        CLOCK,
        TRAJECTORY_STATE,
        AERO_COEFFICIENTS,
        PITCH_STATE,
        AIR_DATA,
        DEPLOY_COMMAND,
        DEPLOY_LOGIC_STATUS,
        VEHICLE_EVENT,
        STEP_ACK,
    )
}
"""Type name -> layout, for every type of topics.TYPES."""

_LEADING_TIME = Layout("the leading builtin_interfaces/Time", [("stamp", TIME)]).reader(
    "stamp.sec", "stamp.nanosec"
)


def stamp_ns(data: bytes | bytearray | memoryview) -> int:
    """Sim time (ns) of the leading builtin_interfaces/Time of a recorded CDR message.

    Every type of topics.TYPES starts with a Time (`stamp`, or `clock` for /clock) right after
    the encapsulation header. Times before the epoch are clamped to 0, since MCAP times are
    unsigned. ValueError if DATA is too short or not plain CDR.
    """
    sec, nanosec = _LEADING_TIME.read(data)
    return max(0, sec * _NS_PER_S + nanosec)
