# systemd: the orientd.service unit and the settings file it reads, installed with orientd.
#   orientd.service        written at install time for the prefix used (`cmake --install build
#                          --prefix DIR` too): ExecStart is PREFIX/bin/orientd, the settings
#                          SYSCONFDIR/orientd/orientd.conf (/etc/orientd for the /usr prefix)
#   orientd-build.service  the same unit starting this build's orientd, for
#                          `systemd-analyze verify` in the tests (it checks that ExecStart exists)
set(ORIENT_CONF_FILE /etc/orientd/orientd.conf)
set(ORIENT_BINDIR ${PROJECT_BINARY_DIR}/daemon)
configure_file(orientd.service.in ${CMAKE_CURRENT_BINARY_DIR}/orientd-build.service @ONLY)

# The install-time prefix decides the paths: the unit and the settings file are placed by the
# same script so they cannot disagree. The settings file is the administrator's once installed:
# an existing one is never overwritten.
install(CODE "
  set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
  if(prefix STREQUAL \"/usr\")
    set(sysconf /etc)
  else()
    set(sysconf \"\${prefix}/${CMAKE_INSTALL_SYSCONFDIR}\")
  endif()
  set(ORIENT_BINDIR \"\${prefix}/${CMAKE_INSTALL_BINDIR}\")
  set(ORIENT_CONF_FILE \"\${sysconf}/orientd/orientd.conf\")
  configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/orientd.service.in\"
    \"${CMAKE_CURRENT_BINARY_DIR}/orientd.service\" @ONLY)
  file(INSTALL \"${CMAKE_CURRENT_BINARY_DIR}/orientd.service\"
    DESTINATION \"\${prefix}/lib/systemd/system\")
  if(EXISTS \"\$ENV{DESTDIR}\${ORIENT_CONF_FILE}\")
    message(STATUS \"Kept: \$ENV{DESTDIR}\${ORIENT_CONF_FILE}\")
  else()
    file(INSTALL \"${CMAKE_CURRENT_SOURCE_DIR}/orientd.conf\" DESTINATION \"\${sysconf}/orientd\"
      PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
  endif()")
