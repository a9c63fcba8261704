# bench/: the load generator (orient-load), the codec micro-benchmark (orient-codec-bench) and
# bench/run, which `make bench` calls to measure orientd against the machine's own limits.
# Nothing here runs under ctest except one smoke test of a few seconds.
add_executable(orient-load
  load_main.c load_net.c load_send.c load_sink.c load_rx.c load_sub.c load_blast.c
  load_latency.c)
target_link_libraries(orient-load PRIVATE orient_proto ${MATH_LIBRARY} orient_options)

add_executable(orient-codec-bench codec_bench.c)
target_link_libraries(orient-codec-bench PRIVATE orient_proto PkgConfig::CJSON orient_options)

if(BUILD_TESTING)
  # Every tool for a fraction of a second against a real orientd and against each other (sender
  # -> bare sink, bare sendmmsg loop -> listener): proves bench/run and its tools work.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME bench_smoke_runs_every_tool_against_orientd
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run ${CMAKE_BINARY_DIR} --smoke)
  set_tests_properties(bench_smoke_runs_every_tool_against_orientd PROPERTIES TIMEOUT 60)
endif()

# orientd's own tick_run, driven directly with one subscriber (links the daemon's library).
add_executable(orient-tick-bench tick_bench.c)
target_link_libraries(orient-tick-bench PRIVATE orientd_server ${MATH_LIBRARY} orient_options)

# What authentication costs a request: handle_datagram open, with --keys unsigned, and signed,
# against libsodium's BLAKE2b alone over the same bytes.
add_executable(orient-auth-bench auth_bench.c)
target_link_libraries(orient-auth-bench PRIVATE orientd_state PkgConfig::SODIUM ${MATH_LIBRARY}
  orient_options)

# NATS alone, a publisher and a subscriber: the reference of the federation's rows (measure 11).
add_executable(orient-nats-bench nats_bench.c)
target_link_libraries(orient-nats-bench PRIVATE PkgConfig::NATS orient_options)

# The tick's own work and memory against objects, subscribers and distinct filters, with a frame
# sink that only counts (measure 12's scale curves; links the daemon's state library).
add_executable(orient-scale-bench scale_bench.c)
target_link_libraries(orient-scale-bench PRIVATE orientd_state ${MATH_LIBRARY} orient_options)

# Freshness of every value subscribers get, from orientd and from Redis pub/sub measured the
# same way (measure 13).
find_package(Threads REQUIRED)
add_executable(orient-fresh-bench fresh_bench.c)
target_link_libraries(orient-fresh-bench PRIVATE orient_proto Threads::Threads ${MATH_LIBRARY}
  orient_options)
