builtin_interfaces/Time stamp
string id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
