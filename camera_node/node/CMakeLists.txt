# The camera_node executable: wires the camera library to capture, DDS, configuration and time.
add_library(asparagus_camera_msgs STATIC tile_msg.cc)
target_link_libraries(asparagus_camera_msgs PUBLIC asparagus_camera asparagus_dds)
asparagus_warnings(asparagus_camera_msgs)

add_executable(camera_node camera_node_main.cc)
target_link_libraries(camera_node PRIVATE asparagus_camera_msgs asparagus_camera_capture asparagus_feature_msgs
  opencv_imgproc)
asparagus_warnings(camera_node)
