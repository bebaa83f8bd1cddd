# What every command shares (command.h) and the model-spec options of index, evaluate and
# evaluate-fingers (model_spec_options.h); the `motiondb` binary.
add_library(motiondb_cli_common STATIC
  command.cc
  command.h
  model_spec_options.cc
  model_spec_options.h
)
target_include_directories(motiondb_cli_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(motiondb_cli_common PUBLIC motiondb Boost::program_options PRIVATE motiondb_warnings)

add_executable(motiondb_cli main.cc)
install(TARGETS motiondb_cli RUNTIME DESTINATION bin)
set_target_properties(motiondb_cli PROPERTIES OUTPUT_NAME motiondb)
target_compile_definitions(motiondb_cli PRIVATE MOTIONDB_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(motiondb_cli PRIVATE motiondb_cli_common motiondb_importers motiondb_inspect
                      motiondb_indexer motiondb_query motiondb_eval_commands motiondb_warnings)
