"""rclpy glue over the orbit_opt core: message conversion and nodes."""
