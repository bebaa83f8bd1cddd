# `motiondb import` and `motiondb segment`: captures into a store, and its segments again. Option
# parsing and output around libmotiondb's import pipeline; cli/main.cc registers the commands.
add_library(motiondb_importers STATIC
  import_command.cc
  import_command.h
  segment_command.cc
  segment_command.h
)
target_include_directories(motiondb_importers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_importers
  PUBLIC motiondb motiondb_cli_common
  PRIVATE motiondb_warnings)
