# orientctl: the command-line client.
add_executable(orientctl main.c)
target_link_libraries(orientctl PRIVATE orient_proto PkgConfig::LIBUV orient_options)
