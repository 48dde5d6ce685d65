"""The generated Python message class of a ROS type name (needs the ROS environment)."""

from __future__ import annotations

import importlib


def message_class(type_name: str):
    """The rosidl-generated Python class of 'pkg/msg/Type' (e.g. siad_msgs/msg/PitchState).

    Raises ValueError for a name that is not of that form; ImportError or AttributeError if the
    interface package is not installed or has no such type.
    """
    parts = type_name.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"type {type_name!r} is not accepted; accepted is pkg/msg/Type")
    package, namespace, name = parts
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)
