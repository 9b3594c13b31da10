# Thesis §5.5.2, scenario 1 (Fig. 5.8/5.9): the folded arm unfolds to θ1 along a 4-s quintic in
# joint space (eq. 5.55), tracked by the NMPC under its torque and joint limits. A checkout of the
# arm before the rendezvous: the target is far off. The operator sends one telecommand.
name: unfold
description: unfold the folded arm to θ1 (a joint-space quintic tracked by the NMPC), then station keeping
pacing: lockstep
timeout_s: 150            # wall seconds
max_sim_s: 30             # simulated seconds: done in about 5
record: true
dashboard: true
target:
  position: [-0.2, 8.0, 1.8]
script:
  - {when: start, command: manoeuvre, arguments: [path=unfold]}
until: state:station_keeping      # back in station keeping after the manoeuvre
success:
  final_state: station_keeping
  manoeuvres_done: [unfold]
  max_torque_ratio: 1.0
  max_final_joint_speed_rad_s: 0.01
