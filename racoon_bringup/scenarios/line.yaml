# Thesis §5.5.3 (Fig. 5.11): the tool runs a straight line outward from the shoulder to 1.25 m,
# beyond the arm's reach (1.13 m), so the reference drives the arm into its stretched singularity.
# The NMPC's anti-singularity dampers (eq. 5.42–5.45) hold the smallest singular value of the tool's
# generalized Jacobian at σ_uf = 0.02. First the arm unfolds.
name: line
description: unfold, then a line into the stretched-arm singularity (anti-singularity dampers)
pacing: lockstep
timeout_s: 200
max_sim_s: 40
record: true
dashboard: true
target:
  position: [-0.2, 8.0, 1.8]
script:
  - {when: start, command: manoeuvre, arguments: [path=unfold]}
  - {when: "state:station_keeping", command: manoeuvre, arguments: [path=line]}
until: state:station_keeping
success:
  final_state: station_keeping
  manoeuvres_done: [unfold, line]
  min_sigma: 0.02                   # σ_uf (thesis §5.5.3)
  max_torque_ratio: 1.0
