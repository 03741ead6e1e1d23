# camera_node/capture: the capture adaptor (Aravis cameras, dataset replay) delivering Frames.
# Devices, files and clock live here, not in the pure asparagus_camera library.
# Frame recordings (frame_recording.h) are MCAP written and read by recording/'s libraries, their
# messages common/frame_msgs.h's (tests/layering allows the capture adaptor exactly these).
add_library(asparagus_camera_capture STATIC aravis_capture.cc dataset_replay.cc frame_recording.cc)
asparagus_headers(asparagus_camera_capture PUBLIC aravis_capture.h capture.h dataset_replay.h frame_recording.h)
target_link_libraries(asparagus_camera_capture PUBLIC asparagus_common asparagus_dataset asparagus_frame asparagus_gige_stream PkgConfig::ARAVIS
  opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads asparagus_recording asparagus_recording_io
  PRIVATE asparagus_frame_msgs asparagus_idl_schemas)
asparagus_warnings(asparagus_camera_capture)

add_subdirectory(test)
