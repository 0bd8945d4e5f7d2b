"""tests/control: the pure onboard cores, table-driven, at integer-ns time, without rclpy."""
