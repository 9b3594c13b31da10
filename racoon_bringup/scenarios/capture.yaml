# The full capture mission (thesis ch. 5.5, scenario 4; docs/architecture.md §6): from the folded arm, unfold,
# align with the tumbling target's grapple fixture, close in, grasp, stabilise. The operator only
# starts it; the AMM does the rest.
name: capture
description: approach, track and capture the tumbling target, then stabilise it (autonomous)
pacing: lockstep          # deterministic and faster than real time; realtime for a paced lab
scheduling: normal        # fifo: the dynamics and the OBDH on SCHED_FIFO, each on a core (needs root)
real_time_factor: 1.0     # realtime pacing only
timeout_s: 300            # wall seconds
max_sim_s: 60             # simulated seconds: the mission completes in about 18
record: true
dashboard: true
target:                   # docs/architecture.md §6 default tumble; --set target.omega_deg_s=[1.5,-1.0,2.5]
  omega_deg_s: [0.5, 2.0, 1.0]
script:
  - {when: start, command: start}   # as soon as the lab is ready; the OBDH waits for a capture window itself
until: state:complete
success:
  final_state: complete
  max_capture_position_error_m: 0.005
  max_capture_orientation_error_deg: 1.0   # issue 6's requirement
  max_capture_relative_speed_mps: 0.005
  max_final_target_rate_deg_s: 0.05
  min_distance_m: 0.02          # the planner's inner distance d_uf: nothing closer before the grasp
  max_unplanned_contacts: 0     # no contact but the grasp (contact physics: racoon_dynamics.contact)
  max_torque_ratio: 1.0
campaign:                       # ./racoon campaign capture --envelope near|any (racoon_bringup/campaign.py)
  near:
    description: the tumbles the mission expects, from about the default attitude
    tumble_rate_deg_s: [0.0, 3.0]   # uniform, about an axis uniform on the sphere (body frame)
    attitude_within_deg: 30.0       # the initial attitude: uniform on SO(3) within 30 deg of the default …
    clear_start: true               # … where the servicer starts clear of the target (all 200 of seed 1 do)
    start_s: [0.0, 20.0]            # the operator's start telecommand, uniform
    sensor_seed: per_run            # the sensors' noise: a seed per run
    max_sim_s: 200                  # an evasion, a synchronisation (≤ 60 s) and the compound's detumble fit
    safe_hold_watch_s: 30           # a declined run goes on 30 s in safe hold: the evasion's outcome is in it
  any:
    description: the same tumbles from any attitude
    tumble_rate_deg_s: [0.0, 3.0]
    attitude_within_deg: 180.0      # uniform on SO(3) …
    clear_start: true               # … where the servicer starts clear of the target (35 of 200 start inside it)
    start_s: [0.0, 20.0]
    sensor_seed: per_run
    max_sim_s: 300
    safe_hold_watch_s: 30
