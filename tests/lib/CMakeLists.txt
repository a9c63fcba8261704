# tests/lib: liborient. cmocka unit tests of its modules, the public API against a scripted
# fake daemon (a UDP socket in the test process: fakeorient.h), and the API against the real
# orientd ($ORIENTD, from a generator expression, so the sanitizer configuration tests the
# sanitizer daemon).
function(orient_lib_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE orient_static PkgConfig::CMOCKA orient_options)
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  set_tests_properties(${T_NAME} PROPERTIES TIMEOUT 120
    ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>")
endfunction()

orient_lib_test(NAME test_objtab SOURCES test_objtab.c)
orient_lib_test(NAME test_client_fake SOURCES test_client_fake.c fakeorient.c)
find_package(Threads REQUIRED)
target_link_libraries(test_client_fake PRIVATE Threads::Threads)
orient_lib_test(NAME test_client_orientd SOURCES test_client_orientd.c orientd.c)

# The installed library, headers, liborient.pc, programs and Python package, used from a
# temporary prefix by a program built with pkg-config alone.
add_test(NAME lib_installed
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_installed.py)
# In the sanitizer build the installed library needs the sanitizer runtime: the program is
# built with it too (ORIENT_CONSUMER_CFLAGS), as a user of that build would have to.
set(ORIENT_CONSUMER_CFLAGS "")
if(ORIENT_SANITIZE)
  set(ORIENT_CONSUMER_CFLAGS "-fsanitize=address,undefined")
endif()
set_tests_properties(lib_installed PROPERTIES TIMEOUT 120 RESOURCE_LOCK install_manifest
  ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENT_BUILD_DIR=${PROJECT_BINARY_DIR};ORIENT_CONSUMER_CFLAGS=${ORIENT_CONSUMER_CFLAGS};PYTHONDONTWRITEBYTECODE=1")
