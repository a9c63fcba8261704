# tests/integration: orientd over loopback, driven by Python 3 (standard library only). Each
# test file starts its own orientd on port 0 (harness.py); ORIENTD points at this build's
# binary (ORIENTCTL at its orientctl), so the sanitizer configuration tests the sanitizer daemon.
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
  packaging)
foreach(t ${ORIENT_IT_TESTS})
  add_test(NAME it_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(it_${t} PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENTCTL=$<TARGET_FILE:orientctl>;ORIENT_BUILD=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
# it_packaging builds the Debian package, which installs through this build's
# install_manifest.txt, as lib_installed does.
set_tests_properties(it_packaging PROPERTIES RESOURCE_LOCK install_manifest)

