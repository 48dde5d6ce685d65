"""interface.layouts against the message classes rosidl generated, and against real CDR.

Two independent references: the generated Python classes (field names and types in
declaration order, `get_fields_and_field_types`) and the bytes two serializers write:
rclpy's (the Fast CDR typesupport every node uses) and rosbags' (also big endian). Values are
compared exactly: reading a field at an offset either finds the serialized bytes or does not.
"""

from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from siad_sim_nodes.interface import layouts, topics
from siad_sim_nodes.interface.messages import message_class
from siad_sim_nodes.nodes.lockstep import ACK_TOPICS, ack_from_cdr
from siad_sim_nodes.recording import message_definition

TYPES = sorted(set(topics.TYPES.values()))
IDL_NAMES = {"float64": "double", "float32": "float", "bool": "boolean", "byte": "octet"}
"""ROS .msg primitive -> the name rosidl's Python classes report."""


def distinct_values(layout) -> dict:
    """A different, exactly representable value for every fixed field of LAYOUT."""
    values = {}
    for index, (name, ros_type) in enumerate(layout.declared):
        if ros_type == layouts.TIME:
            values[name] = (1000 + index, 7 + index)
        elif ros_type == "uint64":
            values[name] = 2**40 + index
        elif ros_type == "uint32":
            values[name] = 70_000 + index
        elif ros_type == "float64":
            values[name] = 0.5 + 1.25 * index
        elif ros_type == "bool":
            values[name] = index % 2 == 0
        else:
            raise AssertionError(f"no test value for {ros_type}")
    return values


def expected_fields(layout, values) -> dict:
    out = {}
    for name, value in values.items():
        if isinstance(value, tuple):
            out[f"{name}.sec"], out[f"{name}.nanosec"] = value
        else:
            out[name] = value
    return out


def rclpy_message(type_name: str, values: dict):
    """A generated message with VALUES; variable-length fields get content too, so that a
    wrong prefix length would show."""
    msg = message_class(type_name)()
    for name, value in values.items():
        if isinstance(value, tuple):
            getattr(msg, name).sec, getattr(msg, name).nanosec = value
        else:
            setattr(msg, name, value)
    for name, field_type in msg.get_fields_and_field_types().items():
        if field_type == "string":
            setattr(msg, name, "seventeen letters")
        elif field_type == "sequence<double>":
            setattr(msg, name, [1.5, -2.5, 3.5])
        elif field_type == "sequence<string>":
            setattr(msg, name, ["a", "bc"])
    return msg


def test_every_recorded_type_has_a_layout():
    assert set(layouts.LAYOUTS) == set(topics.TYPES.values())


@pytest.mark.parametrize("type_name", TYPES)
def test_layout_fields_are_the_generated_class_fields_in_order(type_name):
    layout = layouts.LAYOUTS[type_name]
    generated = list(message_class(type_name).get_fields_and_field_types().items())
    declared = [(name, IDL_NAMES.get(t, t)) for name, t in layout.declared]
    assert generated[: len(declared)] == declared
    if layout.variable is None:
        assert len(generated) == len(declared)  # the layout is the whole message
    else:
        name, field_type = generated[len(declared)]
        assert name == layout.variable
        assert field_type == "string" or field_type.startswith("sequence<")


@pytest.mark.parametrize("type_name", TYPES)
def test_every_field_reads_back_from_rclpy_cdr(type_name):
    layout = layouts.LAYOUTS[type_name]
    values = distinct_values(layout)
    data = serialize_message(rclpy_message(type_name, values))
    expected = expected_fields(layout, values)
    assert set(expected) == set(layout.fields)
    for name, value in expected.items():
        assert layout.reader(name).read(data) == (value,), name
    backwards = tuple(reversed(layout.fields))  # any order, any subset in one reader
    assert layout.reader(*backwards).read(data) == tuple(expected[n] for n in backwards)
    if layout.variable is None:  # the whole message; serializers round its length up to 4 bytes
        assert layout.size <= len(data) < layout.size + 4


@pytest.mark.parametrize("little_endian", [True, False])
@pytest.mark.parametrize("type_name", TYPES)
def test_every_field_reads_back_from_rosbags_cdr_in_both_byte_orders(type_name, little_endian):
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(message_definition(type_name), type_name))
    layout = layouts.LAYOUTS[type_name]
    values = distinct_values(layout)
    data = bytes(
        store.serialize_cdr(rosbags_message(store, type_name, values), type_name, little_endian=little_endian)
    )
    expected = expected_fields(layout, values)
    assert layout.reader(*layout.fields).read(data) == tuple(expected[n] for n in layout.fields)


def rosbags_message(store, type_name, values):
    import numpy as np

    fields = {}
    for name, (kind, detail) in store.fielddefs[type_name][1]:
        if name in values and isinstance(values[name], tuple):
            sec, nanosec = values[name]
            fields[name] = store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        elif name in values:
            fields[name] = values[name]
        elif getattr(kind, "name", "") == "BASE":
            fields[name] = "seventeen letters" if detail[0] == "string" else 0
        elif detail[0][1][0] == "string":
            fields[name] = ["a", "bc"]
        else:
            fields[name] = np.array([1.5, -2.5, 3.5])
    return store.types[type_name](**fields)


@pytest.mark.parametrize("topic", sorted(ACK_TOPICS))
def test_lockstep_acks_read_step_and_next_step(topic):
    msg = rclpy_message(topics.TYPES[topic], {})
    msg.step = 41
    has_next = ACK_TOPICS[topic][1]
    if has_next:
        msg.next_step = 57
    assert ack_from_cdr(topic, serialize_message(msg)) == ((41, 57) if has_next else (41, 42))


def test_short_or_foreign_cdr_is_refused_with_the_type_name():
    reader = layouts.PITCH_STATE.reader("alpha")
    data = serialize_message(rclpy_message(topics.TYPES[topics.PITCH], {}))
    with pytest.raises(ValueError, match="too short for siad_msgs/msg/PitchState"):
        reader.read(data[:-9])  # alpha is intact, but the prefix is not: refused as a whole
    with pytest.raises(ValueError, match="encapsulation 0007 is not accepted"):
        reader.read(b"\x00\x07" + data[2:])  # XCDR2 aligns differently
    with pytest.raises(ValueError, match="has no fixed-offset field damping_cmq"):
        layouts.AERO_COEFFICIENTS.reader("damping_cmq")


def test_offsets_follow_the_alignment_rule():
    """A uint32 before a float64 is padded to 8 (XCDR1); siad_msgs need none, this layout does."""
    probe = layouts.Layout("probe/msg/Probe", [("stamp", layouts.TIME), ("n", "uint32"), ("x", "float64")])
    assert probe.offset("n") == 12 and probe.offset("x") == 20 and probe.size == 28
