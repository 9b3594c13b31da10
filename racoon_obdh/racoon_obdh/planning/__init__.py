"""Path and trajectory planning of the OBDH (thesis ch. 4, §2.3.3, §5.5.4). No rclpy."""
