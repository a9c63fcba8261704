# orientd: the daemon. Its modules form two libraries so that unit tests can link them, and
# orientd itself is a thin main over them.

# orientd_state: the state modules, no I/O: the containers, addresses, the object store,
# smoothing and interpolation, per-source limits, cookies, subscribers, removed names, counters,
# the state that holds them, the request path and the tick, which reach the world only through
# the interfaces they are given (handle.h's reply sink, tick.h's frame sink).
add_library(orientd_state STATIC
  htab.c
  netaddr.c
  store.c
  smooth.c
  interp.c
  delay.c
  tree.c
  source.c
  clock.c
  cookie.c
  keyring.c
  sub.c
  tap.c
  removed.c
  merge.c
  stats.c
  log.c
  config.c
  state.c
  handle.c
  tick.c
  snapshot.c)
target_include_directories(orientd_state PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orientd_state PUBLIC orient_proto PkgConfig::LIBUV PkgConfig::SODIUM
  ${MATH_LIBRARY} PRIVATE orient_options)
# --http-root's default: the viewer where `make install` puts it (web/CMakeLists.txt).
set_source_files_properties(config.c PROPERTIES COMPILE_DEFINITIONS
  ORIENT_WEB_DIR="${CMAKE_INSTALL_FULL_DATADIR}/orientd/web")

# orientd_server: the I/O side: the loop, the UDP socket, signals, the ticker's timer and
# sendmmsg batches, the state file's writes, the messages to systemd.
add_library(orientd_server STATIC
  mmsg.c
  ticker.c
  persist.c
  notify.c
  ws.c
  fed.c
  server.c)
target_include_directories(orientd_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orientd_server
  PUBLIC orientd_state orient_proto PkgConfig::LIBUV PkgConfig::CJSON PkgConfig::SODIUM
  PkgConfig::SYSTEMD PkgConfig::LWS PkgConfig::NATS
  PRIVATE orient_options)

add_executable(orientd main.c)
target_link_libraries(orientd PRIVATE orientd_server orient_options)
