# Unit tests of proto/quat.c, one executable per topic; included from tests/unit/CMakeLists.txt.
orient_unit_test(NAME test_quat SOURCES test_quat.c)
orient_unit_test(NAME test_quat_euler SOURCES test_quat_euler.c)
orient_unit_test(NAME test_quat_slerp SOURCES test_quat_slerp.c)
# Known values from scipy (tests/data/gen_quat_reference.py), read at run time: no scipy needed.
orient_unit_test(NAME test_quat_reference SOURCES test_quat_reference.c)
target_compile_definitions(test_quat_reference PRIVATE
  ORIENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
