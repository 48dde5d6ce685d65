# siad-sim uq: the declared input uncertainties of M_alpha=10 (the default of `siad-sim uq`).
#
# Every input has a distribution and a basis: where its range comes from. Table factors
# multiply the reconstructed tables' free parameters (siad_sim_nodes/core/reconstruction.py,
# TableVariant); their ranges are the one-at-a-time intervals over which every constraint
# of the calibration still holds (python tools/calibrate.py --ranges, docs/calibration.md).
# Distributions: uniform {low, high}, normal {mean, sigma, optional low/high clip},
# triangular {low, mode, high}, choice {values, optional weights}.
cases_per_siad: 2000
seed: 20240611
siads: [isotensoid, tension_cone]
# The C_mq table is rebuilt per set of its three factors; the cases draw them from this many
# Latin-hypercube sets (each used equally often), so a batch-engine block holds at most this
# many tables (batch/engine.py MAX_TABLES). The other inputs are drawn per case.
table_variants: 64
inputs:
  density_scale:
    distribution: uniform
    low: 0.85
    high: 1.10
    basis: >-
      Glenn Mars model x0.85-1.10. Low end: a MarsGRAM-average profile is 16 % thinner than the
      Glenn formula at 13.5 km (0.0041 against 0.0049 kg/m^3, physics notes); high end +10 %,
      a seasonal and day-to-day dispersion (assumption).
  initial_alpha_deg:
    distribution: uniform
    low: 1.0
    high: 3.0
    basis: >-
      Paper Table 1 gives alpha = 2 deg at Mach 6; +-1 deg is the assumed knowledge of the
      entry attitude there (assumption).
  initial_alpha_dot_deg:
    distribution: uniform
    low: -8.0
    high: 8.0
    basis: >-
      Table 1's alpha-dot = 0 is one phase of a 2 deg oscillation; at the aeroshell's pitch
      frequency at Mach 6 (4.1 rad/s, this model) its rate reaches +-8 deg/s, so any phase is
      as plausible.
  mass_reading:
    distribution: choice
    values: [includes_stowed_siad, excludes_stowed_siad]
    basis: >-
      Tables 2 and 3 do not say whether the aeroshell's 3500 kg / 3800 kg m^2 include the
      stowed SIAD (issue 13); both readings, equally likely.
  inflation_duration_s:
    distribution: uniform
    low: 0.5
    high: 2.0
    basis: >-
      Nominal 1 s (paper Sec. II.C); half to twice that, ram-air isotensoid and
      gas-generator tension cone inflation being untested at these conditions (assumption).
  deploy_mach:
    distribution: uniform
    low: 4.9
    high: 5.1
    basis: >-
      Nominal Mach 5 (paper Sec. II.A); +-0.1 is twice the 0.05 Mach accuracy with which the
      deploy logic commands the SIAD on sensed air data (campaign tests of nominal sensors).
  cmq_shoulder_scale:
    distribution: uniform
    low: 0.96
    high: 1.04
    basis: >-
      Calibration: the C_mq shoulder (the unstable level below Mach 2.8) is pinned by the
      nominal M_alpha=10; every constraint holds for factors 0.96-1.04 and one breaks at 0.95
      and 1.05 (tools/calibrate.py --ranges, docs/calibration.md).
  cmq_edge_scale:
    distribution: uniform
    low: 0.7
    high: 1.3
    basis: >-
      Calibration: no constraint breaks for band-edge factors 0.7-1.3, the whole scanned
      range; the paper says only that the band widens as Mach falls, so +-30 % is an
      assumption bounded by that scan.
  cmq_core_width_scale:
    distribution: uniform
    low: 0.5
    high: 2.0
    basis: >-
      Calibration: no constraint breaks for zero-alpha core widths 0.33-3 times 0.3 deg (the
      paper: +2.7 "over a short range of angle-of-attack"); half to twice is an assumption
      inside that range.
  siad_cm_alpha_scale:
    distribution: uniform
    low: 0.9
    high: 1.1
    basis: >-
      Both SIADs' C_m_alpha level. The paper's qualitative statements fix only the
      isotensoid / tension-cone ratio (frequency ratio, cycles); the nominal M_alpha=10 pins
      the common level to +-1 % only through the oscillation phase at deployment
      (tools/calibrate.py --ranges), which a reconstruction cannot claim to know. +-10 %, the
      spread of blunt-body C_m_alpha estimates, is an assumption.
  siad_cl_alpha_scale:
    distribution: uniform
    low: 0.8
    high: 1.2
    basis: >-
      The SIAD lift slopes are assumed (near -C_A for blunt bodies; the paper calls the heave
      term minor): +-20 %, no calibration constraint pins them.
  aeroshell_cm_alpha_scale:
    distribution: uniform
    low: 0.8
    high: 1.2
    basis: >-
      The aeroshell C_m_alpha is a modified-Newtonian estimate standing in for the MER
      ballistic-range data (not public); +-20 %, the usual Newtonian-versus-data difference
      for 70 deg sphere-cones (assumption). It acts before deployment only.
