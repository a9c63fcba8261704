# orientctl: the command-line client, on top of liborient (lib/: the connection, the stream of
# a subscription, the object table). Its modules form a library so that unit tests can link
# them; main.c only calls cli_parse and cli_run.
add_library(orientctl_lib STATIC
  args.c        # numbers and ORIENTATION options
  cli.c         # option tables, help, parsing, dispatch
  report.c      # messages about the connection: no answer, error replies, -v -v's trace
  output.c      # round-trip numbers, orientations, JSON lines
  session.c     # a subscription run to its end: signals, --duration (watch, monitor, tree)
  nameset.c     # list's set of names printed
  forest.c      # tree's objects in print order
  cmd_update.c  # set, rotate, spin
  cmd_query.c   # get, list, delete, stats, ping, send
  cmd_watch.c   # watch
  cmd_monitor.c # monitor
  cmd_tf.c      # tf
  cmd_tree.c    # tree
  cmd_keygen.c  # keygen
  cmd_tap.c     # tap, record
  cmd_replay.c  # replay
)
target_include_directories(orientctl_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(orientctl_lib PUBLIC orient_static PRIVATE orient_options)

add_executable(orientctl main.c)
target_link_libraries(orientctl PRIVATE orientctl_lib orient_options)
