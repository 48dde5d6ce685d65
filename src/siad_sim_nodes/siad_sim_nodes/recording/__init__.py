"""Recording of siad-sim runs as rosbag2 folders (metadata.yaml version 9 + MCAP), without rosbag2.

- `bag`: ROS-free writing, reading, validation and repair of recordings.
- `compare`: differences between two recorded runs (events and alpha history).
- `play`: republishing a recording onto ROS (needs rclpy).

The recorder node itself is `siad_sim_nodes.nodes.recorder`.
"""

from .bag import (
    BagError,
    BagReader,
    BagWriter,
    RecordedMessage,
    RepairReport,
    TopicInfo,
    message_definition,
    open_bag,
    repair_bag,
    stamp_ns,
    type_description_hash,
)

__all__ = [
    "BagError",
    "BagReader",
    "BagWriter",
    "RecordedMessage",
    "RepairReport",
    "TopicInfo",
    "message_definition",
    "open_bag",
    "repair_bag",
    "stamp_ns",
    "type_description_hash",
]
