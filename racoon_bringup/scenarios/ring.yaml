# Thesis §5.5.3 (Fig. 5.10): the tool draws a figure eight ("infinite ring", 0.40 × 0.16 m, 10 s)
# past two spheres and a cylinder, virtual keep-out volumes placed on the arm's swept path
# (racoon_obdh.planning.manoeuvres). The planner's reference ignores them; the NMPC's anti-collision
# dampers (eq. 5.38–5.41) keep the arm beyond d_uf = 20 mm. First the arm unfolds.
name: ring
description: unfold, then the figure eight past three keep-out volumes (anti-collision dampers)
pacing: lockstep
timeout_s: 200
max_sim_s: 40             # done in about 16
record: true
dashboard: true
target:
  position: [-0.2, 8.0, 1.8]
script:
  - {when: start, command: manoeuvre, arguments: [path=unfold]}
  - {when: "state:station_keeping", command: manoeuvre, arguments: [path=ring]}
until: state:station_keeping
success:
  final_state: station_keeping
  manoeuvres_done: [unfold, ring]
  min_planner_distance_m: 0.02      # d_uf (thesis §5.5.3): the dampers hold the arm beyond it
  max_torque_ratio: 1.0
