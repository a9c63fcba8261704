# systemd: the orientd.service unit and the settings file it reads, installed with orientd.
#   orientd.service        for the install prefix: ExecStart is PREFIX/bin/orientd, the
#                          settings SYSCONFDIR/orientd/orientd.conf (/etc/orientd for /usr)
#   orientd-build.service  the same unit starting this build's orientd, for
#                          `systemd-analyze verify` in the tests (it checks that ExecStart exists)
set(ORIENT_CONF_FILE ${CMAKE_INSTALL_FULL_SYSCONFDIR}/orientd/orientd.conf)
set(ORIENT_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
configure_file(orientd.service.in ${CMAKE_CURRENT_BINARY_DIR}/orientd.service @ONLY)
set(ORIENT_BINDIR ${PROJECT_BINARY_DIR}/daemon)
configure_file(orientd.service.in ${CMAKE_CURRENT_BINARY_DIR}/orientd-build.service @ONLY)

# PREFIX/lib/systemd/system: /usr/lib/systemd/system for /usr, and systemd also searches
# /usr/local/lib/systemd/system.
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/orientd.service
  DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
# The settings file is the administrator's once installed: an existing one is never overwritten.
install(CODE "
  set(conf \"\$ENV{DESTDIR}${ORIENT_CONF_FILE}\")
  if(EXISTS \"\${conf}\")
    message(STATUS \"Kept: \${conf}\")
  else()
    file(INSTALL \"${CMAKE_CURRENT_SOURCE_DIR}/orientd.conf\"
      DESTINATION \"${CMAKE_INSTALL_FULL_SYSCONFDIR}/orientd\" PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
  endif()")
