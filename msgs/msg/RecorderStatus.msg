# Progress of the recorder: what it has received and written so far.
builtin_interfaces/Time stamp  # sim time of the latest /clock the recorder saw
string[] topics  # recorded topic names
uint64[] counts  # messages received per topic, same order as topics, 1
uint32[] publishers  # publishers the recorder is matched with per topic, same order as topics, 1
uint64 bytes_written  # bytes written to the MCAP file so far, B
float64 last_flush_wall_time  # wall-clock time of the latest chunk flush, s since the epoch
string output_dir  # the bag folder being recorded ('' between the runs of a graph), 1
