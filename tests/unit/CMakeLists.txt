# Unit tests of proto/: one executable per topic.
orient_unit_test(NAME test_quat SOURCES test_quat.c)
