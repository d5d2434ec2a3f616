string measurement_source_name
string metrics_source
string unit
builtin_interfaces/Time window_start
builtin_interfaces/Time window_stop
statistics_msgs/StatisticDataPoint[] statistics
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: statistics_msgs/StatisticDataPoint
uint8 data_type
float64 data
