# A 3Dconnexion space mouse (spacenav_node's /spacenav/joy): six axes, two buttons.
linear_axes: [0, 1, 2]     # push: tool x, y, z
angular_axes: [3, 4, 5]    # twist: about tool x, y, z
linear_scale: 0.03         # [m/s] at full deflection (the OBDH caps at 0.05)
angular_scale: 0.05        # [rad/s] (cap 0.1)
deadzone: 0.1
deadman_button: -1         # the puck springs back to zero: no dead-man button needed
frame: tool
