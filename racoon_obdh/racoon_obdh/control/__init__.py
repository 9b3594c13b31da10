"""Motion control of the OBDH (thesis ch. 5): model, prediction, prioritised QP. No rclpy."""
