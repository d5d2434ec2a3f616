builtin_interfaces/Time stamp
# Steering tire angle [rad]. Positive: left, Negative: right
float32 steering_tire_angle
