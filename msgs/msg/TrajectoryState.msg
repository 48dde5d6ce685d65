# Point-mass entry trajectory state of the vehicle at one lockstep step.
builtin_interfaces/Time stamp  # sim time of this state
uint64 step  # lockstep step index, 1
float64 time  # time since run start, s
float64 mach  # Mach number, 1
float64 velocity  # planet-relative speed, m/s
float64 altitude  # altitude above the reference radius, m
float64 flight_path_angle  # flight path angle, rad, negative below the local horizon
float64 density  # atmospheric density, kg/m^3
float64 dynamic_pressure  # 0.5 rho V^2, Pa
float64 speed_of_sound  # m/s
uint64 next_step  # next step at which the clock waits for the trajectory node: step + 1, or 0 when an end condition is met (the run ends after this step), 1
