# fusion_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(fusion_node_config_proto fusion_node_config.proto)
