"""Where an installed vehicle_sim finds its own files, and its first start.

    share.py    the package's share directory (config/default.yaml: the default car), for a
                colcon install, a pip install and a source checkout alike
    kernels.py  numba's cache of the model's kernels: is it filled, fill it (the one-time compile
                that makes the node's first start take about a second instead of tens)

No ROS import: the node (vehicle_sim.ros) and setup.py's build hook use both.
"""
