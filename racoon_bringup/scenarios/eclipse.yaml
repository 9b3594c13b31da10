# The capture mission through an eclipse (thesis §2.3.2: the lighting condition is one the AMM
# switches on). The Earth's shadow falls while the arm aligns with the fixture: the camera loses the
# target, the AMM holds ("target not lit") and resumes in sunlight, then captures as in `capture`.
# One second of shadow: a longer hold lets the tumble carry the fixture out of joint 1's reach
# (the mission then aborts cleanly, racoon_obdh's out_of_reach); a GEO eclipse of an hour would be
# waited out in station keeping, not in the middle of a capture.
name: eclipse
description: the capture mission with the Earth's shadow falling during the alignment (hold, resume)
pacing: lockstep
timeout_s: 300
max_sim_s: 60
record: true
dashboard: true
dynamics:
  eclipses: "5.2:6.2"       # simulated seconds; align starts at ~4.9 s (the wait for a window from ~4.3 s)
script:
  - {when: start, command: start}
until: state:complete
success:
  final_state: complete
  held_for: ["target not lit: the servicer is in the Earth's shadow"]
  max_capture_position_error_m: 0.005
  max_capture_orientation_error_deg: 1.0   # issue 6's requirement
  max_capture_relative_speed_mps: 0.005
  max_final_target_rate_deg_s: 0.05
  min_distance_m: 0.02
  max_unplanned_contacts: 0     # no contact but the grasp (contact physics: racoon_dynamics.contact)
  max_torque_ratio: 1.0
