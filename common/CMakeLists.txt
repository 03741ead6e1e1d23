# asparagus_common: geometry, time, logging, configuration, command lines. No DDS, so node libraries
# can use it.
asparagus_proto_library(asparagus_config_proto config/options.proto config/rig.proto config/dds.proto
  config/features.proto
  config/pacing.proto)

add_library(asparagus_common STATIC clock_jump.cc command_line.cc config.cc deadline_sleep.cc endpoint_qos.cc geometry.cc
  lockstep.cc log.cc node_main.cc rig.cc state_file.cc stats.cc time.cc worker.cc)
# The contracts (ground_tile.h, ground_image.h, hypothesis.h, track.h, harvest_target.h, odometry.h,
# rig_calibration.h) and stamp_joiner.h are header-only.
asparagus_headers(asparagus_common PUBLIC clock_jump.h command_line.h config.h deadline_sleep.h endpoint_qos.h geometry.h
  ground_image.h ground_tile.h harvest_target.h hypothesis.h lockstep.h log.h node_main.h odometry.h rig.h
  rig_calibration.h stamp_joiner.h state_file.h stats.h time.h track.h worker.h)
# ground_tile.h and ground_image.h hold their cells in a cv::Mat.
target_link_libraries(asparagus_common PUBLIC asparagus_config_proto Eigen3::Eigen Threads::Threads opencv_core)
asparagus_warnings(asparagus_common)

# asparagus_dds: DDS helpers and message conversions, for node executables and tests only;
# raw_dds: any topic as its serialized bytes; topic_catalogue: each topic's type, QoS profile and IDL.
add_library(asparagus_dds STATIC contract_msgs.cc dds.cc diagnostics.cc msg_conversions.cc progress.cc raw_dds.cc
  topic_catalogue.cc)
target_link_libraries(asparagus_dds PUBLIC asparagus_common asparagus_msgs fastrtps opencv_core PRIVATE asparagus_idl_schemas)
target_compile_definitions(asparagus_dds PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_headers(asparagus_dds PUBLIC contract_msgs.h dds.h diagnostics.h msg_conversions.h progress.h
  raw_dds.h topic_catalogue.h topics.h)
asparagus_warnings(asparagus_dds)

# asparagus_frame: a camera's raw frame and its decoding (every capture source, camera_node, the
# calibration tools).
add_library(asparagus_frame STATIC frame_decode.cc)
target_link_libraries(asparagus_frame PUBLIC asparagus_common opencv_core opencv_imgproc)
asparagus_headers(asparagus_frame PUBLIC frame.h frame_decode.h)
asparagus_warnings(asparagus_frame)

# asparagus_frame_msgs: a raw frame as the CameraFrame message and its CDR bytes (camera_node's frame
# recordings).
add_library(asparagus_frame_msgs STATIC frame_msgs.cc)
target_link_libraries(asparagus_frame_msgs PUBLIC asparagus_frame asparagus_dds)
asparagus_headers(asparagus_frame_msgs PUBLIC frame_msgs.h)
asparagus_warnings(asparagus_frame_msgs)

# asparagus_gige_stream: the one way the project opens an Aravis stream (camera_node's capture, the
# simulated cameras' tests and tools). Aravis only.
add_library(asparagus_gige_stream STATIC gige_stream.cc)
asparagus_headers(asparagus_gige_stream PUBLIC gige_stream.h)
target_link_libraries(asparagus_gige_stream PUBLIC PkgConfig::ARAVIS)
asparagus_warnings(asparagus_gige_stream)

# asparagus_features: the sparse image features camera_node extracts and calib_node matches.
add_library(asparagus_features STATIC features.cc)
target_link_libraries(asparagus_features PUBLIC asparagus_common opencv_core opencv_features2d)
asparagus_headers(asparagus_features PUBLIC features.h)
asparagus_warnings(asparagus_features)

# The features as DDS messages (camera_node sends them, calib_node reads them).
add_library(asparagus_feature_msgs STATIC feature_msgs.cc)
target_link_libraries(asparagus_feature_msgs PUBLIC asparagus_features asparagus_dds)
asparagus_headers(asparagus_feature_msgs PUBLIC feature_msgs.h)
asparagus_warnings(asparagus_feature_msgs)
