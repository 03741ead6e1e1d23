# sim/gige: the simulator's GigE Vision cameras (Aravis fake cameras) and the in-process path.
add_library(asparagus_sim_gige STATIC camera_server.cc frame_provider.cc)
asparagus_headers(asparagus_sim_gige PUBLIC camera_server.h frame_provider.h)
target_link_libraries(asparagus_sim_gige PUBLIC asparagus_common asparagus_dataset PkgConfig::ARAVIS
  opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
asparagus_warnings(asparagus_sim_gige)

# The trigger generator of lockstep pacing, for sim_serve (DDS).
add_library(asparagus_lockstep_trigger STATIC lockstep_trigger.cc)
target_link_libraries(asparagus_lockstep_trigger PUBLIC asparagus_sim_gige asparagus_dds)
asparagus_headers(asparagus_lockstep_trigger PUBLIC lockstep_trigger.h)
asparagus_warnings(asparagus_lockstep_trigger)

add_executable(sim_serve sim_serve.cc)
target_link_libraries(sim_serve PRIVATE asparagus_lockstep_trigger asparagus_sim_dataset)
asparagus_warnings(sim_serve)

add_executable(sim_gige_rate sim_gige_rate.cc)
target_link_libraries(sim_gige_rate PRIVATE asparagus_sim_gige asparagus_gige_stream)
asparagus_warnings(sim_gige_rate)

add_subdirectory(test)
