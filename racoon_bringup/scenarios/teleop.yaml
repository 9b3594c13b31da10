# A manual tele-operation session (thesis §1.2.3, §2.2.1): the operator starts the mission, takes
# the arm over in manual mode as soon as it is unfolded and tracking (on the wait's entry; in align
# when a window came at once), which stops the autonomous wait, so the session does not depend on
# when the start lands in the tumble; and moves the tool with Joy input through the delayed relay;
# the dead man stops it when the stream stops. Joy strokes: seconds of simulated time after the
# lab's manual-mode ack, axes as the space-mouse mapping reads them.
name: teleop
description: manual tele-operation through the relay, driven by a script of Joy input
pacing: lockstep
timeout_s: 200
max_sim_s: 40
record: true
dashboard: true
script:
  - {when: start, command: start}
  - {when: "state:tracking", command: set_mode, arguments: [mode=manual]}
joy:
  - {at: 1.0, axes: [0, 0, -1, 0, 0, 0], for: 1.0, then: zero}      # back along the tool's z
  - {at: 3.0, axes: [0.8, 0, 0, 0, 0, 0], for: 1.0, then: silence}  # sideways, then the cable is pulled
until: "joy_done:2.0"      # two simulated seconds after the last stroke
success:
  min_manual_tool_travel_m: 0.03   # 0.03 m/s for 1 s back, 0.024 m/s for 1 s (+ dead man) sideways
  max_final_tool_speed_mps: 0.003  # stopped: the dead man (0.5 s) and the link (0.27 s) later
  max_torque_ratio: 1.0
