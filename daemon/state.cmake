# orientd_state: the daemon's pure state modules (no I/O, unit-tested in tests/unit/daemon):
# the object store, smoothing and interpolation, per-source limits and address cookies.
add_library(orientd_state STATIC
  ${CMAKE_CURRENT_LIST_DIR}/store.c
  ${CMAKE_CURRENT_LIST_DIR}/smooth.c
  ${CMAKE_CURRENT_LIST_DIR}/interp.c
  ${CMAKE_CURRENT_LIST_DIR}/source.c
  ${CMAKE_CURRENT_LIST_DIR}/cookie.c)
target_include_directories(orientd_state PUBLIC ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(orientd_state PUBLIC orient_proto PkgConfig::SODIUM ${MATH_LIBRARY}
  PRIVATE orient_options)
