# man: orientd(8) and orientctl(1), made by help2man from the programs' own --help (one source:
# the flag and command tables), with the prose of orientd.h2m and orientctl.h2m and a COMMANDS
# section of every command's --help (commands.sh). Written to man8/ and man1/ here, so that
# MANPATH=build/man finds them, and installed to share/man.
find_program(HELP2MAN help2man REQUIRED)
set(ORIENT_MAN_DIR ${CMAKE_CURRENT_BINARY_DIR})
set(h2m ${HELP2MAN} --no-info --no-discard-stderr)

add_custom_command(OUTPUT ${ORIENT_MAN_DIR}/man8/orientd.8
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ORIENT_MAN_DIR}/man8
  COMMAND ${h2m} --section 8 --include ${CMAKE_CURRENT_SOURCE_DIR}/orientd.h2m
    --output ${ORIENT_MAN_DIR}/man8/orientd.8 $<TARGET_FILE:orientd>
  DEPENDS orientd ${CMAKE_CURRENT_SOURCE_DIR}/orientd.h2m
  COMMENT "help2man orientd.8" VERBATIM)

add_custom_command(OUTPUT ${ORIENT_MAN_DIR}/orientctl-commands.h2m
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/commands.sh $<TARGET_FILE:orientctl>
    > ${ORIENT_MAN_DIR}/orientctl-commands.h2m
  DEPENDS orientctl ${CMAKE_CURRENT_SOURCE_DIR}/commands.sh VERBATIM)

add_custom_command(OUTPUT ${ORIENT_MAN_DIR}/man1/orientctl.1
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ORIENT_MAN_DIR}/man1
  COMMAND ${h2m} --section 1 --include ${CMAKE_CURRENT_SOURCE_DIR}/orientctl.h2m
    --include ${ORIENT_MAN_DIR}/orientctl-commands.h2m
    --output ${ORIENT_MAN_DIR}/man1/orientctl.1 $<TARGET_FILE:orientctl>
  DEPENDS orientctl ${CMAKE_CURRENT_SOURCE_DIR}/orientctl.h2m
    ${ORIENT_MAN_DIR}/orientctl-commands.h2m
  COMMENT "help2man orientctl.1" VERBATIM)

add_custom_target(man ALL DEPENDS ${ORIENT_MAN_DIR}/man8/orientd.8 ${ORIENT_MAN_DIR}/man1/orientctl.1)
install(FILES ${ORIENT_MAN_DIR}/man8/orientd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
install(FILES ${ORIENT_MAN_DIR}/man1/orientctl.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
