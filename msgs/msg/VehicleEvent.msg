# Discrete vehicle event (inflation, parachute deployment, alpha limit, model range, end of run).
uint8 SIAD_INFLATION_START=1
uint8 SIAD_INFLATED=2
uint8 PARACHUTE_DEPLOYED=3
uint8 RUN_END=4
uint8 ALPHA_LIMIT_EXCEEDED=5
uint8 MODEL_RANGE_EXCEEDED=6  # |alpha| left the range of a table or of the linear model (detail says which)
uint8 OUTSIDE_MODEL=7  # from here on the pitch model does not apply (after the parachute command): alpha is NaN
uint8 ENVELOPE_LIMIT_EXCEEDED=8  # the envelope of alpha (through its peaks) reached the limit: sim_time and true_mach are its crossing

builtin_interfaces/Time stamp  # sim time of the event
uint64 step  # lockstep step index during which it happened, 1
float64 sim_time  # exact time of the event, s (between steps for ALPHA_LIMIT_EXCEEDED)
float64 true_mach  # 1
float64 sensed_mach  # 1, NaN where no sensed value applies
float64 alpha  # angle of attack, rad: true (signed) for ALPHA_LIMIT_EXCEEDED, ENVELOPE_LIMIT_EXCEEDED and MODEL_RANGE_EXCEEDED, sensed for command events
string detail  # free-text detail
uint8 event  # one of the constants above, 1
