# python/: the orient package (pure Python, no build step) and its tests. Each test file
# starts the build's orientd ($ORIENTD, from a generator expression, so the sanitizer
# configuration tests the sanitizer daemon) on a free loopback port; PYTHONPATH is this folder,
# as a user's would be.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(ORIENT_PY_TESTS
  protocol      # no daemon: constants against proto/msg.h, signing, checks, key files, Pose
  client        # every request, errors, batches as one datagram, retries, timeouts
  subscription  # frames, renewal, cookie expiry, lapse, restart, a lossy relay
  assembly      # a scripted fake daemon: lost, reordered, late parts; keyframes; restarts
  auth          # orientd --keys: key files, permissions, signed streams
  tap           # the raw tap: entries, filters, renewal, the rate's losses, admin only
  doctests)     # the docstrings and python/README.md
foreach(t ${ORIENT_PY_TESTS})
  add_test(NAME py_${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.py)
  set_tests_properties(py_${t} PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "ORIENTD=$<TARGET_FILE:orientd>;PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()

# Pose against scipy's Rotation: Debian's python3-scipy lives in /usr/bin/python3, which may
# not be the interpreter found above (that may be a separate Python without Debian's modules).
# Registered only where that interpreter has scipy.
find_program(ORIENT_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(ORIENT_SYSTEM_PYTHON)
  execute_process(COMMAND ${ORIENT_SYSTEM_PYTHON} -c "import scipy"
    RESULT_VARIABLE ORIENT_HAVE_SCIPY OUTPUT_QUIET ERROR_QUIET)
  if(ORIENT_HAVE_SCIPY EQUAL 0)
    add_test(NAME py_scipy
      COMMAND ${ORIENT_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_protocol.py Poses)
    set_tests_properties(py_scipy PROPERTIES
      TIMEOUT 120
      ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
  endif()
endif()
