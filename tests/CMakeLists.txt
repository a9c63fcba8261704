# The test suites, all under ctest: unit tests (cmocka), corpus replay, and integration tests
# that drive the real orientd and orientctl over loopback (Python 3 standard library only).
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# orient_unit_test(NAME n SOURCES s... [LIBS l...]): one cmocka executable, one ctest test.
function(orient_unit_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} orient_proto PkgConfig::CMOCKA orient_options)
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  set_tests_properties(${T_NAME} PROPERTIES TIMEOUT 120)
endfunction()

add_subdirectory(unit)              # proto/: quaternion mathematics and the wire codec
add_subdirectory(fuzz)              # replays the fuzz corpus through the parser
add_subdirectory(unit/daemon)       # daemon/ modules: store, smoothing, subscribers, limits
add_subdirectory(integration)       # orientd over loopback
add_subdirectory(integration/cli)   # orientctl against a real orientd
add_subdirectory(lib)               # liborient: units, a fake daemon, the real orientd

# web/orient.js, the JavaScript client, under Node against the real orientd (node:test). Node 20
# has WebSocket only behind --experimental-websocket, Node 22 without it, Debian 12's Node 18 not
# at all (the WebSocket cases then say they are skipped, and the UDP ones run).
find_program(ORIENT_NODE node REQUIRED)
execute_process(COMMAND ${ORIENT_NODE} --experimental-websocket -e 0
  RESULT_VARIABLE ORIENT_NODE_WS_FLAG OUTPUT_QUIET ERROR_QUIET)
set(ORIENT_NODE_ARGS --no-warnings)
if(ORIENT_NODE_WS_FLAG EQUAL 0)
  list(APPEND ORIENT_NODE_ARGS --experimental-websocket)
endif()
add_test(NAME js_client
  COMMAND ${ORIENT_NODE} ${ORIENT_NODE_ARGS} --test ${CMAKE_CURRENT_SOURCE_DIR}/js/test_orient.mjs)
set_tests_properties(js_client PROPERTIES TIMEOUT 120
  ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>")
