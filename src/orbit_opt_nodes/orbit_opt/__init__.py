"""orbit_opt: ROS-free core for minimum-fuel finite-thrust orbit transfers."""
