"""The ROS 2 shell around the functional core (vehicle_sim.session, model, params): everything
that imports rclpy or ROS message packages, apart from the bag tools.

    node.py           VehicleSimNode (executable `vehicle_sim_node`): assembles the parts below
    params_bridge.py  params files <-> ROS parameters: declare, describe, validate on set
    pacing.py         real-time pacing of the publish boundaries, /diagnostics, SCHED_FIFO
    lockstep.py       lockstep stepping: who answered the open control period, and the wait
    publishers.py     output publishers that publish only while subscribed
    messages.py       model outputs -> ROS messages (and their CDR bytes)
    maneuver.py       executable `vehicle_sim_maneuver`
    offline.py        a Session run offline into a bag (the manoeuvre's --offline, kept runs)
    runtime.py        the one place rclpy is started and shut down (every executable, testing)
    live/             live view: markers, URDF, /tf, Foxglove server

This package's __init__ imports nothing.
"""
