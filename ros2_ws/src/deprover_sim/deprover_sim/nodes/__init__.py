"""rclpy node shells of the simulator side: the plant (world) and the bag recorder."""
