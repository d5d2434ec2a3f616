shape_msgs/MeshTriangle[] triangles
geometry_msgs/Point[] vertices
================================================================================
MSG: shape_msgs/MeshTriangle
uint32[3] vertex_indices
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
