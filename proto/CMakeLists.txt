# orient_proto: what orientd and orientctl share (quaternion mathematics, wire codec).
add_library(orient_proto STATIC
  quat.c
  numfmt.c
  msg.c
  msg_parse.c
  msg_fast.c
  msg_typed.c
  msg_encode.c
  msg_frame.c
  msg_reply.c
  glob.c
  auth.c
  keyfile.c
  fedrec.c)
target_include_directories(orient_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orient_proto PUBLIC PkgConfig::CJSON PkgConfig::SODIUM ${MATH_LIBRARY}
  PRIVATE orient_options)
