"""rclpy node shells of the onboard software."""
