"""Decoding recorded CDR into message objects, pluggable as in mcap's reader.

A decoder factory (`mcap.decoder.DecoderFactory`) is asked, per channel, for a decoder of its
message encoding and schema; the first that returns one decodes that channel's messages. Both
factories here decode from the schema recorded in the bag (so a recording made with older
message definitions decodes as it was written) and need no ROS installation:

- `mcap_ros2.decoder.DecoderFactory` (the default of `BagReader`): `ros2msg` schemas, messages
  as dynamic classes with attribute access, sequences as lists;
- `TypestoreDecoderFactory`: a `rosbags` typestore built from the schema, `ros2msg` or
  `ros2idl`; messages are rosbags dataclasses with numpy arrays for numeric sequences and the
  message constants as class attributes (what the Rerun replay uses).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mcap.decoder import DecoderFactory
from mcap.records import Schema

from .definitions import DEFINITION_DELIMITER

CDR = "cdr"


def default_decoder_factories() -> list[DecoderFactory]:
    """[mcap_ros2's DecoderFactory] (imported when first needed)."""
    from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

    return [Ros2DecoderFactory()]


class TypestoreDecoderFactory(DecoderFactory):
    """Decodes CDR with a rosbags typestore built from each recorded schema (ros2msg, ros2idl)."""

    def __init__(self) -> None:
        self._decoders: dict[tuple[str, str, bytes], Callable[[bytes], Any]] = {}

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        if message_encoding != CDR or schema is None or schema.encoding not in ("ros2msg", "ros2idl"):
            return None
        key = (schema.name, schema.encoding, schema.data)
        decoder = self._decoders.get(key)
        if decoder is None:
            decoder = self._decoder(schema)
            self._decoders[key] = decoder
        return decoder

    @staticmethod
    def _decoder(schema: Schema) -> Callable[[bytes], Any]:
        """Raises ValueError if the schema does not parse."""
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
        from rosbags.typesys.base import TypesysError

        text = schema.data.decode("utf-8", "replace")
        types: dict = {}
        try:
            if schema.encoding == "ros2msg":
                types.update(get_types_from_msg(text, schema.name))
            else:
                for part in text.split(DEFINITION_DELIMITER + "\n"):
                    if part.startswith("IDL: "):
                        part = part.split("\n", 1)[1]
                    if part.strip():
                        types.update(get_types_from_idl(part))
            store = get_typestore(Stores.EMPTY)
            store.register(types)
        except TypesysError as exc:
            raise ValueError(
                f"the {schema.encoding} schema of {schema.name} does not parse ({exc})"
            ) from None
        name = schema.name
        return lambda data: store.deserialize_cdr(data, name)
