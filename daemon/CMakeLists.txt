# orientd: the daemon. Its modules form libraries so that unit tests can link them.
include(${CMAKE_CURRENT_SOURCE_DIR}/state.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake)
