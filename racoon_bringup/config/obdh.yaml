# Parameters of the `obdh` node (racoon_obdh). Every name below key_file … replay_window is the
# node's own; the rest are fields of racoon_obdh.onboard.OnboardConfig (its comments give units).
# Unknown names are an error. key_file has no default: the telecommand key never lives in the
# repository (racoon_obdh/README.md says how to make one).
obdh:
  ros__parameters:
    telemetry_rate_hz: 10.0         # downlink frames per simulated second
    telemetry_deadline_s: 1.0       # telemetry QoS deadline: the ground calls the link lost after this
    sensor_timeout_s: 2.0           # wall seconds without sensor frames: "the dynamics is gone" (logged once)
    telecommand_max_age_s: 30.0     # older time tags are refused (expired)
    telecommand_max_future_s: 2.0   # time tags further ahead are refused
    replay_window: 64               # sequences this far behind the newest are refused
    sample_time: 0.01               # [s] control period, the dynamics' control_rate_hz
    unfold_duration: 4.0            # [s] approach: the thesis's 4-s quintic unfolding
    retreat_duration: 4.0           # [s] abort: back to the stowed pose
    contact_stop_s: 0.5             # [s] an unplanned contact: the arm held where it felt it, then the retreat
    retreat_clearance_m: 0.03       # [m] a retreat is flown only if its path keeps this far from the predicted target
    capture_wait_s: 60.0            # [s] waiting at the unfolded pose: no capture window rehearsed this long, decline
    standby_max_s: 60.0             # [s] the unfolded arm still not clear of the target after this of standby: decline
    max_standbys: 3                 # standbys a capture may take (a sweep, an evasion; their time is not the wait's)
    max_wave_offs: 1                # captures flown out of reach after the go that retreat and wait again (wait's clock on)
    rehearsal_steps_per_period: 5   # steps of a capture's rehearsal (~0.7 ms each) a period, the arm held
    rehearsal_reach_allowance_deg: 6.0  # [deg] a rehearsed capture keeps the abort's reach margin plus this (flown: ~3° closer seen)
    rehearsal_interval_s: 0.5       # [s] a rehearsal that did not hold: the next starts this much later
    wait_lookahead_s: 8.0           # [s] waiting, the arm is checked against the target predicted this far ahead
    max_repositions: 1              # joint paths to another standoff a capture may take (no window from here)
    max_base_approaches: 1          # base flights to the fixture's standoff a capture may take (none from any pose)
    base_approach_max_m: 2.5        # [m] … moving the centre of mass at most this far
    base_approach_max_turn_deg: 90.0  # [deg] … and turning the servicer at most this much
    max_synchronisations: 1         # synchronisations with the tumble a capture may take (no window otherwise)
    synchronise_max_s: 60.0         # [s] … blending into the target's motion within this
    base_force_limit: 20.0          # [N] the thrusters (auto-flying): an evasion, a base approach
    evade_lookahead_s: 30.0         # [s] the target's predicted motion checked this far ahead against the stowed servicer
    evade_check_interval_s: 1.0     # [s] … a look ahead this often
    evade_checks_per_period: 4      # … this many of its half-second instants a period
    evade_clearance_m: 0.03         # [m] closer than this (d_uf and 10 mm for the prediction): a collision course …
    evade_lead_s: 15.0              # [s] … once this close in time: the base flies out of the target's reach
    evade_margin_m: 0.3             # [m] … until the two bounding spheres are this far apart, on a braking curve …
    evade_speed_gain: 0.5           # [1/s] … and a velocity loop that ends it at rest
    capture_position_m: 0.005       # close the gripper within 5 mm …
    capture_angle_deg: 1.0          # … 1° …
    capture_speed_mps: 0.005        # … and 5 mm/s of the capture point
    track_timeout_s: 2.0            # no relative-navigation fix this long while tracking: hold
    max_phase_angle_deg: 90.0       # lighting guard while tracking: the sun at a larger phase angle holds
    link_timeout_s: 5.0             # link down this long: hold
    max_grasp_retries: 2            # failed grasps before safe hold
    planning_steps_per_period: 20   # a manoeuvre is planned this many steps (~0.1 ms each) a period, the arm held
    stabilised_rate_deg_s: 0.05     # detumbled below this compound rate: complete
    hold_bandwidth: 1.0             # [rad/s] the compound's joints held, critically damped, on its inertia
