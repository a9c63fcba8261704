# orientd: a network orientation-sync daemon (orientd) and its client (orientctl).
# Target-based: every flag and dependency is attached to a target, none is global.
cmake_minimum_required(VERSION 3.18)
project(orientd VERSION 0.1.0 DESCRIPTION "orientation-sync daemon" LANGUAGES C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
# compile_commands.json, for clang-tidy (make lint) and editors.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ORIENT_WERROR "Treat compiler warnings as errors" OFF)
option(ORIENT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ORIENT_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUV REQUIRED IMPORTED_TARGET libuv)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# HTTP and WebSocket on the daemon's loop; its libuv support is a plugin (libwebsockets-evlib-uv)
# that lws loads when the daemon starts its HTTP side.
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
# The federation (--nats): nats.c with its libuv adapter (a header, included by daemon/fed.c).
pkg_check_modules(NATS REQUIRED IMPORTED_TARGET libnats)
find_library(MATH_LIBRARY m REQUIRED)

# orient_options: the warning and sanitizer settings that every target of ours links.
add_library(orient_options INTERFACE)
target_compile_options(orient_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes
  -Wformat=2 -Wundef -Wvla
  $<$<BOOL:${ORIENT_WERROR}>:-Werror>)
target_compile_definitions(orient_options INTERFACE
  _POSIX_C_SOURCE=200809L ORIENT_VERSION="${PROJECT_VERSION}")
if(ORIENT_SANITIZE)
  # float-cast-overflow: gcc's -fsanitize=undefined leaves out the check that a double from the
  # network fits the integer it is converted to.
  target_compile_options(orient_options INTERFACE
    -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  target_link_options(orient_options INTERFACE -fsanitize=address,undefined,float-cast-overflow)
endif()

include(GNUInstallDirs)
add_subdirectory(proto)
add_subdirectory(daemon)
add_subdirectory(lib)               # liborient, the client library
add_subdirectory(client)
add_subdirectory(man)               # orientd(8), orientctl(1) from their --help (help2man)
add_subdirectory(systemd)           # orientd.service and orientd.conf
add_subdirectory(web)               # the 3D viewer and orient.js (--http-root)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
  add_subdirectory(python)          # the Python client package's tests (py_*)
  # Every C file is as clang-format (with the checked-in .clang-format) would write it.
  find_program(CLANG_FORMAT clang-format REQUIRED)
  file(GLOB_RECURSE ORIENT_C_FILES CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/proto/*.[ch] ${PROJECT_SOURCE_DIR}/daemon/*.[ch]
    ${PROJECT_SOURCE_DIR}/client/*.[ch] ${PROJECT_SOURCE_DIR}/lib/*.[ch]
    ${PROJECT_SOURCE_DIR}/examples/*.[ch] ${PROJECT_SOURCE_DIR}/tests/*.[ch]
    ${PROJECT_SOURCE_DIR}/bench/*.[ch])
  add_test(NAME clang_format_clean
    COMMAND ${CLANG_FORMAT} --dry-run --Werror ${ORIENT_C_FILES})
endif()
add_subdirectory(bench)
add_subdirectory(examples)          # a C game loop, a Python robot arm and monitor

# ---- make install / cmake --install build --prefix DIR ------------------------------------
# orientd and orientctl, liborient (lib/CMakeLists.txt: libraries, headers, liborient.pc), the
# Python package, the man pages, the systemd unit and the settings file (their own folders' rules).
# `make uninstall` removes what build/install_manifest.txt lists.
install(TARGETS orientd orientctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Python: a site-packages folder the prefix's python3 searches. Debian's python3 reads
# PREFIX/lib/python3/dist-packages for PREFIX /usr; for another prefix set ORIENT_PYTHON_DIR
# (e.g. lib/python3.11/site-packages) or put this folder on PYTHONPATH.
set(ORIENT_PYTHON_DIR "lib/python3/dist-packages" CACHE STRING
  "Where the orient Python package goes, relative to the install prefix")
install(DIRECTORY python/orient DESTINATION ${ORIENT_PYTHON_DIR}
  PATTERN __pycache__ EXCLUDE PATTERN "*.pyc" EXCLUDE)
# The man pages install from man/CMakeLists.txt, the unit and the settings file from
# systemd/CMakeLists.txt.

# ---- make deb: a Debian package of the same files -------------------------------------------
include(packaging/deb.cmake)
