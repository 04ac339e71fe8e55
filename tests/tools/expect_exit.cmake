# Runs COMMAND (a ;-list) and checks its exit code is CODE and its output matches REGEX.
#   cmake -DCOMMAND="a;b" -DCODE=2 -DREGEX="..." -P expect_exit.cmake
execute_process(COMMAND ${COMMAND} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL CODE)
    message(FATAL_ERROR "exit code ${rc}, expected ${CODE}")
endif()
if(DEFINED REGEX AND NOT "${out}${err}" MATCHES "${REGEX}")
    message(FATAL_ERROR "output does not match '${REGEX}'")
endif()
