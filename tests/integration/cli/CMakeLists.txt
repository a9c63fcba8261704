# tests/integration/cli: orientctl. cmocka unit tests of its argument parsing, output, name
# set and tree's forest, and Python 3 (standard library only) tests that drive the build's
# orientctl against the build's orientd (or a scripted fake, test_cli_fake.py) on a free
# loopback port; both paths come from generator expressions, so the sanitizer configuration
# tests the sanitizer binaries.
orient_unit_test(NAME test_cli_args SOURCES test_cli_args.c LIBS orientctl_lib)
orient_unit_test(NAME test_cli_output SOURCES test_cli_output.c LIBS orientctl_lib)
orient_unit_test(NAME test_cli_nameset SOURCES test_cli_nameset.c LIBS orientctl_lib)
orient_unit_test(NAME test_cli_forest SOURCES test_cli_forest.c LIBS orientctl_lib)

set(ORIENT_CLI_TESTS
  usage     # help, --version, usage errors (exit 2) that send nothing
  commands  # set rotate get list delete stats ping send; exits 1 and 3; handshake; IPv6
  watch     # watch, spin, monitor; Ctrl-C; NDJSON; --local and --velocity
  poses     # set/rotate --pos --translate --parent --detach, get's world pose, tf, tree
  record    # tap, record, replay: a recording replayed into a fresh daemon, the same trajectory
  fake)     # against a scripted fake daemon: out-of-range numbers, list paging races
foreach(t ${ORIENT_CLI_TESTS})
  add_test(NAME cli_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_${t}.py)
  set_tests_properties(cli_${t} PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;ORIENTCTL=$<TARGET_FILE:orientctl>;PYTHONDONTWRITEBYTECODE=1")
endforeach()
