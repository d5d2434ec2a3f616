string name
uint8 type
string description
string additional_constraints
bool read_only
bool dynamic_typing
rcl_interfaces/FloatingPointRange[<=1] floating_point_range
rcl_interfaces/IntegerRange[<=1] integer_range
================================================================================
MSG: rcl_interfaces/FloatingPointRange
float64 from_value
float64 to_value
float64 step
================================================================================
MSG: rcl_interfaces/IntegerRange
int64 from_value
int64 to_value
uint64 step
