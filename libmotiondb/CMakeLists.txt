add_library(motiondb
  src/util/error.cc
  src/util/file_io.cc
  src/util/posix_fd.h
  src/motion/motion.cc
  src/formats/bvh_lexer.h
  src/formats/bvh_reader.cc
  src/formats/bvh_writer.cc
  src/formats/asf.cc
  src/formats/amc.cc
  src/formats/asf_amc_lexer.h
  src/motion/kinematics.cc
  src/features/segmentation.cc
  src/features/gesture_instance.cc
  src/features/gesture_alignment.cc
  src/features/features.cc
  src/features/analysis.cc
  src/util/json.cc
  src/motion/hand_rig.cc
  src/motion/finger_phalanges.cc
  src/motion/rest_correction.cc
  src/store/store.cc
  src/store/store_schema.cc
  src/store/store_takes.cc
  src/store/store_segments.cc
  src/store/store_models.cc
  src/store/store_inspection.cc
  src/store/store_index_state.cc
  src/store/store_impl.h
  src/store/sqlite_statement.h
  src/store/schema_migrations.h
  src/util/sha256.cc
  src/util/crc32c.cc
  src/util/crc32c.h
  src/util/byte_codec.h
  src/util/mapped_file.cc
  src/util/mapped_file.h
  src/index/phase_index.cc
  src/index/phase_index_check_record.cc
  src/index/phase_index_check_record.h
  src/index/phase_index_build.cc
  src/index/phase_index_exact.cc
  src/index/phase_index_exact.h
  src/index/phase_index_flann.cc
  src/index/phase_index_flann.h
  src/index/phase_index_format.cc
  src/index/phase_index_format.h
  src/index/phase_index_impl.h
  src/store/import.cc
  src/formats/labels.cc
  src/learning/rbm.cc
  src/learning/rbm_sampling.cc
  src/learning/rbm_sampling.h
  src/learning/metric.cc
  src/learning/metric_triplets.cc
  src/learning/model_selection.cc
  src/learning/model_spec.cc
  src/learning/model.cc
  src/synthesis/synthesis.cc
  src/synthesis/synthesis_options.cc
  src/synthesis/synthesis_align.cc
  src/synthesis/synthesis_attach.cc
  src/synthesis/synthesis_track.cc
  src/synthesis/synthesis_warp.cc
  src/synthesis/synthesis_internal.h
  src/motion/finger_retarget.cc
  src/learning/finger_motion.cc
  src/index/verify.cc
  src/index/indexing.cc
  src/query/query.cc
  src/query/instance_matching.cc
  src/query/finger_plan.cc
  src/query/query_batch.cc
  src/query/finger_filler.cc
  src/query/query_json.cc
  src/learning/learning_codec.h
  src/learning/learning_random.h
  src/util/json_writer.cc
  src/util/json_writer.h
  src/util/settings_text.cc
  src/util/settings_text.h

)
add_library(motiondb::motiondb ALIAS motiondb)

# The schema migrations, embedded as raw strings so that an installed binary needs no source tree.
# Listed explicitly and in order; a new migration is one more line here (never edit a released one).
set(MOTIONDB_SCHEMA_FILES
  ${PROJECT_SOURCE_DIR}/schemas/0001_init.sql
  ${PROJECT_SOURCE_DIR}/schemas/0002_segments.sql
  ${PROJECT_SOURCE_DIR}/schemas/0003_models.sql
  ${PROJECT_SOURCE_DIR}/schemas/0004_extra_features.sql
  ${PROJECT_SOURCE_DIR}/schemas/0005_metric_selection.sql
  ${PROJECT_SOURCE_DIR}/schemas/0006_relative_index_paths.sql
  ${PROJECT_SOURCE_DIR}/schemas/0007_gesture_instances.sql
  ${PROJECT_SOURCE_DIR}/schemas/0008_instance_calibration.sql
)
set(MOTIONDB_SCHEMA_CC ${CMAKE_CURRENT_BINARY_DIR}/generated/schema_migrations.cc)
string(REPLACE ";" "|" motiondb_schema_inputs "${MOTIONDB_SCHEMA_FILES}")
add_custom_command(
  OUTPUT ${MOTIONDB_SCHEMA_CC}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${MOTIONDB_SCHEMA_CC} -DINPUTS=${motiondb_schema_inputs}
          -P ${PROJECT_SOURCE_DIR}/schemas/embed_schemas.cmake
  DEPENDS ${MOTIONDB_SCHEMA_FILES} ${PROJECT_SOURCE_DIR}/schemas/embed_schemas.cmake
  COMMENT "Embedding schemas/*.sql into libmotiondb"
  VERBATIM)
target_sources(motiondb PRIVATE ${MOTIONDB_SCHEMA_CC})
target_include_directories(motiondb PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_compile_definitions(motiondb PRIVATE
  MOTIONDB_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(motiondb
  PUBLIC Eigen3::Eigen
  PRIVATE $<BUILD_INTERFACE:motiondb_warnings> $<BUILD_INTERFACE:Boost::headers>
          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> SQLite::SQLite3 flann::flann_cpp PkgConfig::LZ4 OpenMP::OpenMP_CXX
          Threads::Threads)
set_target_properties(motiondb PROPERTIES POSITION_INDEPENDENT_CODE ON)
# GCC 12's -O2 vectorizes only loops that need no remainder or aliasing check ("very cheap" cost
# model). The RBM's sampling pass runs over batch-sized columns, so its file gets the dynamic model
# (an element-wise loop: the same results; doc/performance.md, section 4).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/learning/rbm_sampling.cc PROPERTIES COMPILE_OPTIONS
                              "-fvect-cost-model=dynamic")
endif()

# motiondb_eval: the measurement half, outside the product library and never installed: gesture
# and finger evaluation, their reports, the plots and their SVG, and the default-data generator
# (headers in include/motiondb/eval/). The `motiondb` command's evaluate, evaluate-fingers, plot and
# generate, and the tests, link it. Built with the library, it reads two of its private headers:
# util/json_writer.h (every JSON document of motiondb is written one way) and
# synthesis/synthesis_internal.h (the baselines carry fingers as synthesis carries them).
add_library(motiondb_eval STATIC
  src/eval/plot.cc
  src/eval/plot_fingers.cc
  src/eval/plot_hands.cc
  src/eval/svg_writer.cc
  src/eval/svg_writer.h
  src/eval/generator.cc
  src/eval/generator_internal.h
  src/eval/generator_gestures.cc
  src/eval/generator_arm.cc
  src/eval/evaluation.cc
  src/eval/evaluation_data.cc
  src/eval/evaluation_configurations.cc
  src/eval/evaluation_report.cc
  src/eval/evaluation_run.cc
  src/eval/evaluation_shots.cc
  src/eval/evaluation_fold.h
  src/eval/finger_evaluation.cc
  src/eval/finger_evaluation_metrics.cc
  src/eval/finger_evaluation_methods.cc
  src/eval/finger_evaluation_report.cc
  src/eval/finger_evaluation_rerank.cc
  src/eval/finger_evaluation_takes.cc
  src/eval/finger_evaluation_internal.h
  src/eval/finger_tradeoff.cc
  src/eval/within_set_regression.cc
)
target_include_directories(motiondb_eval PRIVATE src)
# The same code generation as the library's (the evaluation's figures are compared bit for bit).
set_target_properties(motiondb_eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(motiondb_eval
  PUBLIC motiondb
  PRIVATE motiondb_warnings Boost::headers nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
          Threads::Threads)

# Installation and the exported CMake package: find_package(motiondb) + motiondb::motiondb.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS motiondb EXPORT motiondbTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/motiondb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN eval EXCLUDE)
install(EXPORT motiondbTargets NAMESPACE motiondb::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/motiondb)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/motiondbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/motiondbConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/motiondb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/motiondbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/motiondbConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/motiondbConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/motiondb)
