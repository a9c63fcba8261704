# tests/integration: orientd over loopback, driven by Python 3 (standard library only). Each
# test file starts its own orientd on port 0 (harness.py); ORIENTD points at this build's
# binary (ORIENTCTL at its orientctl), so the sanitizer configuration tests the sanitizer daemon.
# it_ws needs python3-websockets, which Debian installs for its own interpreter only: it runs
# under /usr/bin/python3 whatever Python3_EXECUTABLE is (a pyenv one, say).
find_program(ORIENT_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
set(ORIENT_IT_TESTS
  requests
  smoothing
  subscriptions
  protection
  lifecycle
  auth
  poses
  state
  service
  systemd
  packaging
  federation)
foreach(t ${ORIENT_IT_TESTS})
  add_test(NAME it_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(it_${t} PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENTCTL=$<TARGET_FILE:orientctl>;ORIENT_BUILD=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
# it_federation runs up to four daemons and three nats-servers at once and asserts their ticks
# stay on time: alone, so that it neither starves nor is starved by the other tests (2 cores).
set_tests_properties(it_federation PROPERTIES RUN_SERIAL TRUE)
add_test(NAME it_ws
  COMMAND ${ORIENT_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_ws.py)
set_tests_properties(it_ws PROPERTIES
  TIMEOUT 120
  ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENTCTL=$<TARGET_FILE:orientctl>;ORIENT_BUILD=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
# it_packaging builds the Debian package, which installs through this build's
# install_manifest.txt, as lib_installed does.
set_tests_properties(it_packaging PROPERTIES RESOURCE_LOCK install_manifest)

# it_viewer: the live 3D viewer (web/) in headless Chromium through Selenium, which Debian
# installs for its own interpreter only (python3-selenium, chromium, chromium-driver); skipped,
# saying why, when Chromium or chromedriver cannot start.
if(NOT ORIENT_DEBIAN_PYTHON3)
  find_program(ORIENT_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
endif()
add_test(NAME it_viewer
  COMMAND ${ORIENT_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.py)
set_tests_properties(it_viewer PROPERTIES
  TIMEOUT 120
  SKIP_REGULAR_EXPRESSION "test_viewer: skipped: "
  ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENTCTL=$<TARGET_FILE:orientctl>;ORIENT_BUILD=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
