# The example team's deploy rule (examples/team_fsw: parachute when sensed Mach < 2.2 and sensed
# |alpha| stayed below 6 deg over the last 1 s) on the tension cone with halved SIAD pitch
# damping (lambda = 0.5, paper Fig. 11), where the rule's condition is met: the nominal
# isotensoid exceeds 10 deg above Mach 2.34 and the rule would never open.
# Run it as a plug-in, as the team's own node in lockstep, or paced:
#   siad-sim run scenarios/fsw/team_rule_tc.yaml
#   siad-sim run scenarios/fsw/team_rule_tc.yaml --fsw-command "python -m team_fsw.node"
#   siad-sim campaign scenarios/fsw/team_rule_tc.yaml --runs 20
name: team_rule_tc
seed: 11
siad: tension_cone
damping: {scale: 0.5}
sensors:
  mach: {white_sigma: 0.01, quantization: 0.001}
  alpha: {white_sigma: 0.2, quantization: 0.01}
deploy_logic:
  plugin: team_fsw.rule:TeamRule
  params: {mach_max: 2.2, alpha_max_deg: 6.0, window_s: 1.0}
requirements:
  parachute_commanded: true
  chute_alpha_max_deg: 10.0
  chute_mach_window: {min: 1.1, max: 2.6}
  siad_mach: {target: 5.0, tolerance: 0.1}
dispersions:
  atmosphere: {density_scale: {dist: normal, sigma: 0.03}}
  initial: {alpha_deg: {dist: uniform, min: 1.0, max: 3.0}}
  damping: {scale: {dist: normal, sigma: 0.05}}
