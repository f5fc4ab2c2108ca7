"""rclpy nodes: thin shells over the plain modules."""
