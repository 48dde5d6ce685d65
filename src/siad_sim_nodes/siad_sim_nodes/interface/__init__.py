"""The graph's interface, language-neutral: topic names and types, QoS, message layouts.

What a node in any ROS 2 client library needs to take part in a run is written down in
docs/fsw_interface.md; these modules are the same facts as code.
"""
