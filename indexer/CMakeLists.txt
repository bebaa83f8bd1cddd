# `motiondb index`: option parsing and output around libmotiondb's training and index building.
# cli/main.cc registers the command.
add_library(motiondb_indexer STATIC
  index_command.cc
  index_command.h
)
target_include_directories(motiondb_indexer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_indexer
  PUBLIC motiondb motiondb_cli_common
  PRIVATE motiondb_warnings)
