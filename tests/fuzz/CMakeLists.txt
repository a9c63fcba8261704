# tests/fuzz: the parser's fuzz targets. Every build replays the seed corpus through them as
# ordinary ctest tests (replay_main.c stands in for libFuzzer); with -DORIENT_FUZZ=ON and clang
# the same targets are also built as libFuzzer binaries (see tests/fuzz/README.md).
set(FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

foreach(target fuzz_msg_request fuzz_msg_reply fuzz_msg_fast)
  add_executable(${target}_replay ${target}.c replay_main.c)
  target_link_libraries(${target}_replay PRIVATE orient_proto orient_options)
  add_test(NAME ${target}_corpus_replay COMMAND ${target}_replay ${FUZZ_CORPUS})
  set_tests_properties(${target}_corpus_replay PROPERTIES TIMEOUT 120)
endforeach()

# The federation record (proto/fedrec.h): its own corpus of records and subject keys.
set(FUZZ_FEDREC_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus-fedrec)
add_executable(fuzz_fedrec_replay fuzz_fedrec.c replay_main.c)
target_link_libraries(fuzz_fedrec_replay PRIVATE orient_proto orient_options)
add_test(NAME fuzz_fedrec_corpus_replay COMMAND fuzz_fedrec_replay ${FUZZ_FEDREC_CORPUS})
set_tests_properties(fuzz_fedrec_corpus_replay PROPERTIES TIMEOUT 120)

# The whole request path (handle_datagram, the tick, the reply policy) on scripts of datagrams:
# its own corpus, since its inputs are scripts rather than single datagrams. The codec's corpus
# is replayed through it too (each file then is one datagram from peer 0's view of its first
# byte), so every parser seed also crosses the daemon.
set(FUZZ_PATH_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus-path)
add_executable(fuzz_request_path_replay fuzz_request_path.c replay_main.c)
target_link_libraries(fuzz_request_path_replay PRIVATE orientd_state orient_options)
add_test(NAME fuzz_request_path_corpus_replay
  COMMAND fuzz_request_path_replay ${FUZZ_PATH_CORPUS} ${FUZZ_CORPUS})
set_tests_properties(fuzz_request_path_corpus_replay PROPERTIES TIMEOUT 120)

if(ORIENT_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ORIENT_FUZZ needs clang: CC=clang cmake -DORIENT_FUZZ=ON ...")
  endif()
  # The codec's sources again, instrumented for coverage, so libFuzzer sees inside the parser.
  get_target_property(proto_sources orient_proto SOURCES)
  list(TRANSFORM proto_sources PREPEND ${PROJECT_SOURCE_DIR}/proto/)
  # ...and the daemon's, for the request path.
  get_target_property(state_sources orientd_state SOURCES)
  list(TRANSFORM state_sources PREPEND ${PROJECT_SOURCE_DIR}/daemon/)
  add_executable(fuzz_request_path fuzz_request_path.c ${proto_sources} ${state_sources})
  target_include_directories(fuzz_request_path PRIVATE ${PROJECT_SOURCE_DIR}/proto
                             ${PROJECT_SOURCE_DIR}/daemon)
  target_compile_options(fuzz_request_path PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1)
  target_link_options(fuzz_request_path PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_request_path PRIVATE PkgConfig::CJSON PkgConfig::SODIUM
                        PkgConfig::LIBUV ${MATH_LIBRARY} orient_options)
  add_test(NAME fuzz_request_path_libfuzzer_corpus
    COMMAND fuzz_request_path -runs=0 ${FUZZ_PATH_CORPUS})
  set_tests_properties(fuzz_request_path_libfuzzer_corpus PROPERTIES TIMEOUT 120)
  add_executable(fuzz_fedrec fuzz_fedrec.c ${proto_sources})
  target_include_directories(fuzz_fedrec PRIVATE ${PROJECT_SOURCE_DIR}/proto)
  target_compile_options(fuzz_fedrec PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1)
  target_link_options(fuzz_fedrec PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_fedrec PRIVATE PkgConfig::CJSON PkgConfig::SODIUM ${MATH_LIBRARY}
                        orient_options)
  add_test(NAME fuzz_fedrec_libfuzzer_corpus COMMAND fuzz_fedrec -runs=0 ${FUZZ_FEDREC_CORPUS})
  set_tests_properties(fuzz_fedrec_libfuzzer_corpus PROPERTIES TIMEOUT 120)
  foreach(target fuzz_msg_request fuzz_msg_reply fuzz_msg_fast)
    add_executable(${target} ${target}.c ${proto_sources})
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/proto)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined
                           -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${target} PRIVATE PkgConfig::CJSON PkgConfig::SODIUM ${MATH_LIBRARY}
                          orient_options)
    # libFuzzer's own replay of the corpus (-runs=0 runs each input once)
    add_test(NAME ${target}_libfuzzer_corpus COMMAND ${target} -runs=0 ${FUZZ_CORPUS})
    set_tests_properties(${target}_libfuzzer_corpus PROPERTIES TIMEOUT 120)
  endforeach()
endif()
