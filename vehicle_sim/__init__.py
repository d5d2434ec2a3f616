"""vehicle_sim: linear single-track vehicle and steering-system simulator for ROS 2."""

__version__ = "0.1.0"
