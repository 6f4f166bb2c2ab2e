"""The ROS 2 layer: a thin rclpy node over the solver. Conversions to messages live in conversions.py."""
