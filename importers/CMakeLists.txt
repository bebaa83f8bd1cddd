# `motiondb import` and `motiondb info`: option parsing and output around libmotiondb's import
# pipeline and store. cli/main.cc registers the commands.
add_library(motiondb_importers STATIC
  generate_command.cc
  generate_command.h
  import_command.cc
  import_command.h
  info_command.cc
  info_command.h
  plot_command.cc
  plot_command.h
  segment_command.cc
  segment_command.h
  plot_command.cc
  plot_command.h
)
target_include_directories(motiondb_importers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_importers
  PUBLIC motiondb motiondb_cli_common
  PRIVATE motiondb_warnings)
