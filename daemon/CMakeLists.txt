# orientd: the daemon. Its modules form two libraries so that unit tests can link them, and
# orientd itself is a thin main over them.

# orientd_state: the pure state modules, no I/O: the object store, smoothing and interpolation,
# per-source limits and address cookies.
add_library(orientd_state STATIC
  store.c
  smooth.c
  interp.c
  source.c
  cookie.c)
target_include_directories(orientd_state PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orientd_state PUBLIC orient_proto PkgConfig::SODIUM ${MATH_LIBRARY}
  PRIVATE orient_options)

# orientd_server: the I/O side: loop, socket, handlers, subscribers, tick and broadcast,
# configuration, logs, stats.
add_library(orientd_server STATIC
  config.c
  log.c
  stats.c
  sub.c
  removed.c
  out.c
  handle.c
  tick.c
  server.c)
target_include_directories(orientd_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orientd_server
  PUBLIC orientd_state orient_proto PkgConfig::LIBUV PkgConfig::CJSON PkgConfig::SODIUM
  PRIVATE orient_options)

add_executable(orientd main.c)
target_link_libraries(orientd PRIVATE orientd_server orient_options)
