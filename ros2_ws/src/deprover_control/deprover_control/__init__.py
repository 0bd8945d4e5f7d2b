"""deprover onboard software (ROS-free cores + thin rclpy node shells). Never imports deprover_sim."""
