string<=256 node_namespace
string<=256 node_name
rmw_dds_common/Gid[] reader_gid_seq
rmw_dds_common/Gid[] writer_gid_seq
================================================================================
MSG: rmw_dds_common/Gid
char[16] data
