"""rosbag2 recording and reading of the system's topics (rosbags; no ROS runtime needed)."""
