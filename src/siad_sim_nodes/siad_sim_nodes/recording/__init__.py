"""Recording of siad-sim runs as rosbag2 folders (metadata.yaml version 9 + MCAP), without rosbag2.

- `writer`: BagWriter, the recorder's writer (cuts back to the last complete record on a full disk).
- `reader`: open_bag and BagReader: checked reading, message iteration in log-time order,
  fixed fields by interface.layouts, decoding with pluggable decoder factories (`decoders`).
- `mcapfile`: one MCAP file read within bounds: summary, chunk decoding and CRCs, verification,
  the scan that repair uses.
- `metadata`: metadata.yaml: build, write, read and check.
- `definitions`: .msg definitions and type hashes from the installed interface packages.
- `repair`: repair_bag, rebuilding killed or damaged recordings.
- `compare`: differences between two recorded runs (events and alpha history).
- `play`: republishing a recording onto ROS (needs rclpy).

Every problem with a recording raises siad_sim_nodes.errors.BagError (one line, exit status 2);
a recording that cannot be written raises RecordingError (exit status 1). The recorder node
itself is `siad_sim_nodes.nodes.recorder`.
"""

from ..errors import BagError
from ..interface.layouts import stamp_ns
from .decoders import TypestoreDecoderFactory
from .definitions import message_definition, type_description_hash
from .metadata import TopicInfo, qos_dict
from .reader import BagReader, RecordedMessage, open_bag
from .repair import RepairReport, repair_bag
from .writer import BagWriter

__all__ = [
    "BagError",
    "BagReader",
    "BagWriter",
    "RecordedMessage",
    "RepairReport",
    "TopicInfo",
    "TypestoreDecoderFactory",
    "message_definition",
    "open_bag",
    "qos_dict",
    "repair_bag",
    "stamp_ns",
    "type_description_hash",
]
