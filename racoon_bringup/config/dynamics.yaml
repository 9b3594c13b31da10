# Parameters of the `dynamics` node (racoon_dynamics). Every name is a field of
# racoon_dynamics.core.DynamicsConfig (its docstrings give units); unknown names are an error.
dynamics:
  ros__parameters:
    pacing: realtime              # realtime | lockstep (docs/architecture.md §5)
    real_time_factor: 1.0         # realtime pacing: simulated seconds per wall second
    lockstep_timeout_s: 0.5       # lockstep: wall time to wait for the period's command
    hold_at_start: false          # hold time at zero until /dynamics/start (the lab's bringup releases it)
    control_rate_hz: 100.0        # thesis Ts = 0.01 s
    physics_rate_hz: 1000.0       # RK4 at 1 kHz inside each control period
    flying_mode: auto_flying      # free_floating | free_flying | auto_flying (thesis §2.1); the OBDH
                                  # thrusts only to evade the tumbling target (racoon_obdh.planning.evasion)
                                  # and applies base torque to detumble after capture (free-floating else)
    base_force_limit: 20.0        # [N] per axis, auto-flying
    base_torque_limit: 2.0        # [N·m] per axis, free- and auto-flying
    initial_joint_position: [0.0, -1.5707963267948966, 0.0, 0.0, 0.0, 0.0, 0.0]  # θ0, folded
    target_position: [-0.2, 0.95, 1.8]            # [m] beside the unfolding plane; capture point in reach
    target_orientation_rpy_deg: [180.0, 0.0, 90.0]
    target_velocity: [0.0, 0.0, 0.0]              # [m/s]
    target_omega_deg_s: [0.5, 2.0, 1.0]           # [deg/s] body frame, docs/architecture.md §6
    deadline_periods: 2.0         # no command for this many periods → safe command
    safe_damping: 2.0             # [N·m·s/rad] safe command τ = −K_d θ̇
    reject_ratio: 10.0            # |τ| > ratio · limit is rejected; above the limit it saturates
    capture_position_m: 0.01
    capture_orientation_deg: 5.0
    capture_relative_speed_mps: 0.02
    capture_relative_rate_deg_s: 2.0
    contact_margin: 0.0           # [m] a pair at or below this distance is a contact
    contact_physics: true         # compliant contact (racoon_dynamics.contact); false: bodies pass through
    contact_stiffness: 50000.0    # [N/m] normal spring
    contact_dissipation: 0.5      # [s/m] Hunt–Crossley α (restitution ≈ 0.95 at 0.1 m/s)
    contact_friction: 0.3         # Coulomb μ
    contact_slip_speed: 0.001     # [m/s] friction regularised below this slip speed
    contact_gate_distance: 0.02   # [m] a period starting with every pair farther apart skips the checks
    contact_sensor_threshold_n: 0.2  # [N] the servicer's contact skin (links, gripper, bus) feels a touch above this
    sensor_seed: 7
    navigation_rate_hz: 20.0
    navigation_position_noise_m: 0.005
    navigation_attitude_noise_deg: 0.5
    navigation_loss_probability: 0.02
    navigation_recovery_probability: 0.5
    # Lighting (racoon_dynamics.lighting): no relative-navigation fix while the target is not lit.
    sun_direction: [0.0, -0.5, -1.0]  # world, towards the sun: behind the servicer
    eclipses: ""                  # "start:end, ..." simulated seconds in the Earth's shadow
    max_phase_angle_deg: 90.0     # sun–target–camera angle beyond which the camera sees no lit target
