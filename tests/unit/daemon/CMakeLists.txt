# tests/unit/daemon: cmocka tests of the daemon's modules, one executable per module, each a
# ctest test named after its module.
orient_unit_test(NAME test_seq SOURCES test_seq.c LIBS orientd_state)
orient_unit_test(NAME test_htab SOURCES test_htab.c LIBS orientd_state)
orient_unit_test(NAME test_netaddr SOURCES test_netaddr.c LIBS orientd_state)
orient_unit_test(NAME test_store SOURCES test_store.c LIBS orientd_state)
orient_unit_test(NAME test_interp SOURCES test_interp.c LIBS orientd_state)
orient_unit_test(NAME test_smooth SOURCES test_smooth.c LIBS orientd_state)
orient_unit_test(NAME test_source SOURCES test_source.c LIBS orientd_state)
orient_unit_test(NAME test_clock SOURCES test_clock.c LIBS orientd_state)
orient_unit_test(NAME test_delay SOURCES test_delay.c LIBS orientd_state)
orient_unit_test(NAME test_own_smoothing SOURCES test_own_smoothing.c LIBS orientd_state)
orient_unit_test(NAME test_cookie SOURCES test_cookie.c LIBS orientd_state)
orient_unit_test(NAME test_keyring SOURCES test_keyring.c LIBS orientd_state)
# The cookie test counts cookie.c's calls to sodium_memcmp (both windows compared every time).
target_link_options(test_cookie PRIVATE -Wl,--wrap=sodium_memcmp)

# Out-of-memory paths of the store and the source table: allocations from our static code are
# routed through the test's fault injector (the C library and cmocka are not affected).
orient_unit_test(NAME test_store_oom SOURCES test_store_oom.c LIBS orientd_state)
target_link_options(test_store_oom PRIVATE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc)

# Flags, subscriber groups and expiry, stats and the histogram.
orient_unit_test(NAME test_config SOURCES test_config.c LIBS orientd_state)
orient_unit_test(NAME test_sub SOURCES test_sub.c LIBS orientd_state)
orient_unit_test(NAME test_stats SOURCES test_stats.c LIBS orientd_state)

# The request path and the tick through their interfaces (daemontest.h: a daemon without
# sockets), with time passed in.
orient_unit_test(NAME test_handle SOURCES test_handle.c LIBS orientd_state)
target_compile_definitions(test_handle PRIVATE
  MALFORMED_TABLE="${PROJECT_SOURCE_DIR}/tests/fuzz/malformed.txt")
orient_unit_test(NAME test_tick SOURCES test_tick.c LIBS orientd_state)
orient_unit_test(NAME test_membership SOURCES test_membership.c LIBS orientd_state)
orient_unit_test(NAME test_auth_path SOURCES test_auth_path.c LIBS orientd_state)
orient_unit_test(NAME test_removed SOURCES test_removed.c LIBS orientd_state)
# Poses: the transform tree through the request path, against scipy's world poses and lookups
# (tests/data/gen_tree_reference.py), read at run time: no scipy needed; positions and velocities
# through the request path and the tick; batches.
orient_unit_test(NAME test_tree SOURCES test_tree.c LIBS orientd_state)
target_compile_definitions(test_tree PRIVATE
  TREE_REFERENCE="${PROJECT_SOURCE_DIR}/tests/data/tree_reference.txt")
orient_unit_test(NAME test_velocity SOURCES test_velocity.c LIBS orientd_state)
orient_unit_test(NAME test_batch SOURCES test_batch.c LIBS orientd_state)
orient_unit_test(NAME test_snapshot SOURCES test_snapshot.c LIBS orientd_state)
# Raw taps: the table, and subscribe with "tap":true through the request path.
orient_unit_test(NAME test_tap SOURCES test_tap.c LIBS orientd_state)
orient_unit_test(NAME test_merge SOURCES test_merge.c LIBS orientd_state)
