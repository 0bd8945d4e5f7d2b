"""deprover simulator: the world the onboard software flies in (ROS-free cores + node shells)."""
