"""bearing_health: rolling-element bearing health for ROS 2 Jazzy."""
