# Status of the deploy logic state machine, published at every deploy-logic tick.
# Subscribers that must act on commands in lockstep wait for the status of each tick.
uint8 STATE_CRUISE=0
uint8 STATE_SIAD_ARMED=1
uint8 STATE_SIAD_DEPLOYED=2
uint8 STATE_CHUTE_ARMED=3
uint8 STATE_CHUTE_DEPLOYED=4
uint8 STATE_SAFE=5
uint8 STATE_OTHER=255  # a plug-in's own state (its name is in the run's stats and summary)

builtin_interfaces/Time stamp  # sim time of this status
uint64 step  # lockstep step index of this tick, 1
uint64 next_step  # step index of the next tick, 1
float64 sensed_mach  # latest valid sensed Mach, 1 (NaN if none)
float64 sensed_alpha_envelope  # rad
float64 siad_command_time  # s, NaN until commanded
float64 parachute_command_time  # s, NaN until commanded
uint32 commands_issued  # DeployCommand messages issued so far (latched commands), 1
string fault  # description of the latest detected input fault, empty if none
bool input_stale  # no fresh air data within the staleness limit, 1
bool siad_commanded  # SIAD command issued (latched), 1
bool parachute_commanded  # parachute command issued (latched), 1
uint8 state  # deploy logic state: one of STATE_*, 1
