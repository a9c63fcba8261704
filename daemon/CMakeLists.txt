# orientd: the daemon. Its modules form a library so that unit tests can link them.
add_executable(orientd main.c)
target_link_libraries(orientd PRIVATE orient_proto PkgConfig::LIBUV orient_options)
