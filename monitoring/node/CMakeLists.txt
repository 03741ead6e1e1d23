# The bridge (Foxglove WebSocket + the page, websocketpp on standalone asio) and asparagus_top.
add_executable(asparagus_bridge bridge_main.cc ws_server.cc)
target_link_libraries(asparagus_bridge PRIVATE asparagus_monitoring asparagus_dds
  opencv_imgcodecs Threads::Threads)
# The page's files, from the source tree unless --web-root says otherwise.
target_compile_definitions(asparagus_bridge PRIVATE ASPARAGUS_WEB_ROOT="${PROJECT_SOURCE_DIR}/monitoring/web")
asparagus_headers(asparagus_bridge PRIVATE ws_server.h)
asparagus_warnings(asparagus_bridge)

add_executable(asparagus_top top_main.cc)
target_link_libraries(asparagus_top PRIVATE asparagus_monitoring asparagus_dds)
asparagus_warnings(asparagus_top)
