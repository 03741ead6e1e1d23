# The camera_node executable: wires the camera library to capture, DDS, configuration and time.
add_executable(camera_node camera_node_main.cc)
target_link_libraries(camera_node PRIVATE asparagus_camera asparagus_camera_capture asparagus_feature_msgs
  asparagus_dds opencv_imgproc)
asparagus_warnings(camera_node)
