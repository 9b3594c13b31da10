# A gamepad (joy_node, Xbox layout): left stick x/y, triggers for z, right stick for rotation.
linear_axes: [1, 0, 4]     # left stick up/down → tool x, left/right → y, right stick up/down → z
angular_axes: [-1, -1, 3]  # right stick left/right → about tool z
linear_scale: 0.02
angular_scale: 0.05
deadzone: 0.15
deadman_button: 4          # LB must be held
frame: tool
