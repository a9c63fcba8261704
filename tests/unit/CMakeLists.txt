# Unit tests of proto/: one executable per topic.
include(${CMAKE_CURRENT_SOURCE_DIR}/quat.cmake)

# proto/msg*.c and proto/numfmt.c: the wire codec.
orient_unit_test(NAME test_msg_malformed SOURCES test_msg_malformed.c)
target_compile_definitions(test_msg_malformed PRIVATE
  MALFORMED_TABLE="${PROJECT_SOURCE_DIR}/tests/fuzz/malformed.txt")
orient_unit_test(NAME test_msg_parse SOURCES test_msg_parse.c)
orient_unit_test(NAME test_msg_roundtrip SOURCES test_msg_roundtrip.c)
orient_unit_test(NAME test_msg_frame SOURCES test_msg_frame.c)
orient_unit_test(NAME test_numfmt SOURCES test_numfmt.c)
orient_unit_test(NAME test_msg_doc SOURCES test_msg_doc.c)
target_compile_definitions(test_msg_doc PRIVATE PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/PROTOCOL.md")
