# Unit tests of proto/quat.c, one executable per topic; included from tests/unit/CMakeLists.txt.
orient_unit_test(NAME test_quat SOURCES test_quat.c)
orient_unit_test(NAME test_quat_euler SOURCES test_quat_euler.c)
orient_unit_test(NAME test_quat_slerp SOURCES test_quat_slerp.c)
