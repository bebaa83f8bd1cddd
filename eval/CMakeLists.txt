# The commands that measure and draw, and the one that makes test data: `motiondb evaluate`,
# `motiondb evaluate-fingers`, `motiondb plot` and `motiondb generate`. cli/main.cc registers them.
add_library(motiondb_eval_commands STATIC
  evaluate_command.cc
  evaluate_command.h
  finger_evaluate_command.cc
  finger_evaluate_command.h
  generate_command.cc
  generate_command.h
  plot_command.cc
  plot_command.h
)
target_include_directories(motiondb_eval_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_eval_commands
  PUBLIC motiondb_eval motiondb_cli_common
  PRIVATE motiondb_warnings Threads::Threads)
