# orientd_server: the daemon's I/O side (loop, socket, handlers, subscribers, tick, broadcast,
# config, logs, stats), a library so tests can link it; orientd itself is a thin main.
add_library(orientd_server STATIC
  ${CMAKE_CURRENT_LIST_DIR}/config.c ${CMAKE_CURRENT_LIST_DIR}/log.c ${CMAKE_CURRENT_LIST_DIR}/stats.c
  ${CMAKE_CURRENT_LIST_DIR}/sub.c ${CMAKE_CURRENT_LIST_DIR}/removed.c ${CMAKE_CURRENT_LIST_DIR}/out.c
  ${CMAKE_CURRENT_LIST_DIR}/handle.c ${CMAKE_CURRENT_LIST_DIR}/tick.c ${CMAKE_CURRENT_LIST_DIR}/server.c)
target_include_directories(orientd_server PUBLIC ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(orientd_server
  PUBLIC orientd_state orient_proto PkgConfig::LIBUV PkgConfig::CJSON PkgConfig::SODIUM
  PRIVATE orient_options)

add_executable(orientd ${CMAKE_CURRENT_LIST_DIR}/main.c)
target_link_libraries(orientd PRIVATE orientd_server orient_options)
