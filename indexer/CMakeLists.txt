# `motiondb evaluate` (and, later, `motiondb index`): option parsing and output around
# libmotiondb's evaluation and indexing. cli/main.cc registers the commands.
add_library(motiondb_indexer STATIC
  evaluate_command.cc
  evaluate_command.h
  finger_evaluate_command.cc finger_evaluate_command.h
  index_command.cc
  index_command.h
  model_spec_options.cc
  model_spec_options.h
  verify_command.cc verify_command.h
)
target_include_directories(motiondb_indexer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_indexer
  PUBLIC motiondb motiondb_cli_common
  PRIVATE motiondb_warnings Threads::Threads)
