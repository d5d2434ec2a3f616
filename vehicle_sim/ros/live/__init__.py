"""Live view of a running car: markers, URDF, joint states, /tf, Foxglove server.

    geometry.py  where the body and the wheels are (plain math, no ROS): the functional core
    markers.py   visualization_msgs/MarkerArray on `vehicle_markers` (frame `odom`, REP 105)
    robot.py     the car's URDF (`robot_description`), its `joint_states`, /tf odom -> base_link
    foxglove.py  the optional Foxglove WebSocket server (foxglove-sdk): every output, ROS 2 schemas
    subprotocols.py  its public port: foxglove.websocket.v1 and foxglove.sdk.v1 clients alike
    view.py      LiveView: the node-side adapter that owns the publishers and the server

See docs/visualization.md.
"""
