# examples/: programs for people who start from one. The C game loop links the shared liborient
# (as a user's program would); the Python ones use python/orient. Each runs for a second against
# a real orientd under ctest (tests/lib/run_example.py).
add_executable(game_loop game_loop.c)
target_link_libraries(game_loop PRIVATE orient_shared ${MATH_LIBRARY} orient_options)

if(BUILD_TESTING)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(ORIENT_EX_RUN ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/lib/run_example.py)
  set(ORIENT_EX_ENV "ORIENTD=$<TARGET_FILE:orientd>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
  add_test(NAME example_game_loop COMMAND ${ORIENT_EX_RUN} game_loop
    $<TARGET_FILE:game_loop>)
  add_test(NAME example_robot_arm COMMAND ${ORIENT_EX_RUN} robot_arm
    ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/robot_arm.py)
  add_test(NAME example_monitor COMMAND ${ORIENT_EX_RUN} monitor
    ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/monitor.py)
  set_tests_properties(example_game_loop example_robot_arm example_monitor PROPERTIES
    TIMEOUT 60 ENVIRONMENT "${ORIENT_EX_ENV}")
endif()
