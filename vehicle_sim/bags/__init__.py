"""The bag layer: rosbag2-compatible MCAP bags written, read, recovered and checked without ROS.

mcap (MCAP records), cdr (message decoding), metadata (metadata.yaml) and lock (the recording
lock) are the bottom; writer, reader, salvage, recover and check build on them; cli is the
``vehicle_sim_bag`` executable.
"""
