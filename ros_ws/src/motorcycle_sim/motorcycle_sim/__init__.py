"""Reference engine and motorcycle models around chain_drive's coupled mode.

``engine`` and ``vehicle`` are plain Python (no ROS); ``engine_node`` and
``vehicle_node`` are the thin rclpy nodes ``engine_sim`` and ``vehicle_sim``."""
