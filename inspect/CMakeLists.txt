# `motiondb info` and `motiondb verify`: what a store and its indices hold, and whether they are
# sound; they read and never write. cli/main.cc registers the commands.
add_library(motiondb_inspect STATIC
  info_command.cc
  info_command.h
  verify_command.cc
  verify_command.h
)
target_include_directories(motiondb_inspect PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_inspect
  PUBLIC motiondb motiondb_cli_common
  PRIVATE motiondb_warnings)
