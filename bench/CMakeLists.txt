# bench/: the load generator (orient-load) and the codec micro-benchmark, driven by bench/run
# (`make bench`). Nothing here runs under ctest except one smoke test of about a second.
add_executable(orient-load
  load_main.c load_net.c load_send.c load_sink.c load_rx.c load_sub.c load_blast.c
  load_latency.c)
target_link_libraries(orient-load PRIVATE ${MATH_LIBRARY} orient_options)

if(BUILD_TESTING)
  # Proves the tools work against each other (sender -> bare sink, bare loop -> listener) and
  # that bench/run can drive them; a second at most of traffic, on loopback only.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
endif()
