# Unit tests of proto/: one executable per topic.
# proto/quat.c: the quaternion core.
orient_unit_test(NAME test_quat SOURCES test_quat.c)
orient_unit_test(NAME test_quat_euler SOURCES test_quat_euler.c)
orient_unit_test(NAME test_quat_slerp SOURCES test_quat_slerp.c)
# Known values from scipy (tests/data/gen_quat_reference.py), read at run time: no scipy needed.
orient_unit_test(NAME test_quat_reference SOURCES test_quat_reference.c)
target_compile_definitions(test_quat_reference PRIVATE
  ORIENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

# proto/msg*.c and proto/numfmt.c: the wire codec.
orient_unit_test(NAME test_msg_malformed SOURCES test_msg_malformed.c)
target_compile_definitions(test_msg_malformed PRIVATE
  MALFORMED_TABLE="${PROJECT_SOURCE_DIR}/tests/fuzz/malformed.txt")
orient_unit_test(NAME test_msg_parse SOURCES test_msg_parse.c)
# The fast path against cJSON (tests/fuzz/msg_fast_diff.h, shared with its fuzz target).
orient_unit_test(NAME test_msg_fast SOURCES test_msg_fast.c)
target_compile_definitions(test_msg_fast PRIVATE
  MALFORMED_TABLE="${PROJECT_SOURCE_DIR}/tests/fuzz/malformed.txt"
  FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus")
target_include_directories(test_msg_fast PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)
orient_unit_test(NAME test_msg_roundtrip SOURCES test_msg_roundtrip.c)
orient_unit_test(NAME test_msg_frame SOURCES test_msg_frame.c)
orient_unit_test(NAME test_numfmt SOURCES test_numfmt.c)
orient_unit_test(NAME test_fedrec SOURCES test_fedrec.c)
orient_unit_test(NAME test_glob SOURCES test_glob.c)
orient_unit_test(NAME test_msg_doc SOURCES test_msg_doc.c)
target_compile_definitions(test_msg_doc PRIVATE PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/PROTOCOL.md")

# proto/auth.c and proto/keyfile.c: authenticated requests and key files.
orient_unit_test(NAME test_auth SOURCES test_auth.c)
target_compile_definitions(test_auth PRIVATE
  AUTH_VECTORS="${PROJECT_SOURCE_DIR}/tests/data/auth_vectors.txt"
  PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/PROTOCOL.md")
orient_unit_test(NAME test_keyfile SOURCES test_keyfile.c)
