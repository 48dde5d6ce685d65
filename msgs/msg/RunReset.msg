# A new run of a graph that is already up (docs/fsw_interface.md, "Many runs in one graph"):
# every node resets to this run's spec, then announces READY again. Published by siad-sim's
# supervisor on /siad/run before every run, the first one of a graph included (reliable,
# transient local, depth 1). Not recorded (a control topic, like /recorder/status).
builtin_interfaces/Time stamp  # wall-clock time of the reset, s and ns since the epoch (not sim time)
uint64 run  # the run's index in its campaign (RunSpec.index; 0 for a single run), 1
uint64 sequence  # runs this graph flew before this one (0: the graph was just started), 1
string params_file  # absolute path of the run's ros__parameters YAML (one section per node), 1
