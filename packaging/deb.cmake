# packaging/deb.cmake: `make deb` (cpack -G DEB): one Debian package, orientd, with what
# `make install` puts in /usr (the daemon, orientctl, liborient and its headers and .pc, the
# Python package, the man pages, the systemd unit) and /etc/orientd/orientd.conf as a conffile
# (dpkg keeps an administrator's edits across upgrades). Dependencies come from
# dpkg-shlibdeps, so they name exactly the libraries the binaries link.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME orientd)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "orientd developers <orientd@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "orientation-sync server: named poses over UDP, smoothed and broadcast")
set(CPACK_PACKAGE_DESCRIPTION "orientd holds named object poses (unit quaternions and positions in a
transform tree), accepts updates as JSON over UDP, smooths them on a fixed tick and broadcasts
the interpolated state to subscribers. Includes orientctl, the liborient C library and the
orient Python package.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION net)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# lws loads its libuv support as a plugin, and the viewer serves three.js from libjs-three:
# neither shows in what the binaries link.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, libwebsockets-evlib-uv, libjs-three")
# --nats federates through a NATS server, which may run anywhere.
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "nats-server")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_LIST_DIR}/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
