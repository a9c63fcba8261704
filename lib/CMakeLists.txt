# liborient: the client library (docs in include/orient/orient.h and lib/README.md), built as a
# shared library (liborient.so.MAJOR, only the orient_* and quat_* symbols exported) and a
# static one (liborient.a), both from the same objects: the library's own modules and the
# proto/ codec compiled in (position-independent, hidden). orientctl links the static one.

# The proto/ sources, compiled again for the library: orient_proto is the daemon's (not PIC,
# default visibility), this copy is PIC with every symbol hidden but the quaternion API.
get_target_property(ORIENT_PROTO_SOURCES orient_proto SOURCES)
list(TRANSFORM ORIENT_PROTO_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/proto/)
list(FILTER ORIENT_PROTO_SOURCES EXCLUDE REGEX "/quat\\.c$")

set(ORIENT_LIB_INCLUDES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/proto>)

# orient_objs: everything but quat.c, hidden unless marked ORIENT_EXTERN.
add_library(orient_objs OBJECT
  conn.c        # UDP request/reply, timeout, cookie handshake, signing (internal)
  stream.c      # subscribe, renew, unsubscribe (internal)
  objtab.c      # the table of objects by name (internal)
  world.c       # a subscriber's world state, with the tick of each object (internal)
  assembly.c    # state frames assembled by tick (internal)
  client.c      # the public API: opening, the subscription, orient_poll, the world
  publish.c     # the public API: set, rotate, delete, batches
  query.c       # the public API: get, lookup, ping (blocking)
  errors.c      # the public API: error values and orient_strerror
  uv.c          # the public API: a client on the caller's libuv loop (orient_uv.h)
  ${ORIENT_PROTO_SOURCES})
# orient_quat_objs: the quaternion mathematics, public as <orient/quat.h>.
add_library(orient_quat_objs OBJECT ${PROJECT_SOURCE_DIR}/proto/quat.c)
foreach(t orient_objs orient_quat_objs)
  set_target_properties(${t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${t} PUBLIC ${ORIENT_LIB_INCLUDES})
  target_link_libraries(${t} PUBLIC PkgConfig::LIBUV PkgConfig::CJSON PkgConfig::SODIUM
    PRIVATE orient_options)
  target_compile_definitions(${t} PRIVATE ORIENT_BUILDING)
endforeach()
set_target_properties(orient_objs PROPERTIES C_VISIBILITY_PRESET hidden)

set(ORIENT_LIB_OBJECTS $<TARGET_OBJECTS:orient_objs> $<TARGET_OBJECTS:orient_quat_objs>)

add_library(orient_shared SHARED ${ORIENT_LIB_OBJECTS})
add_library(orient_static STATIC ${ORIENT_LIB_OBJECTS})
set_target_properties(orient_shared PROPERTIES OUTPUT_NAME orient
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
set_target_properties(orient_static PROPERTIES OUTPUT_NAME orient)
foreach(t orient_shared orient_static)
  target_include_directories(${t} PUBLIC ${ORIENT_LIB_INCLUDES}
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${t} PUBLIC PkgConfig::LIBUV PkgConfig::CJSON PkgConfig::SODIUM
    ${MATH_LIBRARY})
endforeach()
# The shared library needs no undefined symbol from its users.
target_link_options(orient_shared PRIVATE -Wl,--no-undefined)
# ...nor of the sanitizer runtime, in the sanitizer build: link it as the objects were built.
target_link_libraries(orient_shared PRIVATE orient_options)

# ---- Installing ----------------------------------------------------------------------------
# The libraries, the public headers (<orient/orient.h>, <orient/orient_uv.h>, and proto/quat.h
# as <orient/quat.h>, beside orient.h, which includes it as "quat.h"), and liborient.pc, written
# at install time so that `cmake --install build --prefix DIR` puts DIR in it.
install(TARGETS orient_shared orient_static
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/orient/orient.h include/orient/orient_uv.h ${PROJECT_SOURCE_DIR}/proto/quat.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/orient)
install(CODE "
  set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
  set(ORIENT_PC_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
  set(ORIENT_PC_INCLUDEDIR \"${CMAKE_INSTALL_INCLUDEDIR}\")
  set(ORIENT_PC_VERSION \"${PROJECT_VERSION}\")
  configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/liborient.pc.in\"
    \"${CMAKE_CURRENT_BINARY_DIR}/liborient.pc\" @ONLY)")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/liborient.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
