add_library(motiondb
  src/error.cc
  src/file_io.cc
  src/posix_fd.h
  src/motion.cc
  src/bvh_lexer.h
  src/bvh_reader.cc
  src/bvh_writer.cc
  src/asf.cc
  src/amc.cc
  src/asf_amc_lexer.h
  src/kinematics.cc
  src/segmentation.cc
  src/gesture_instance.cc
  src/features.cc
  src/analysis.cc
  src/json.cc
  src/plot.cc
  src/plot_fingers.cc
  src/plot_hands.cc
  src/svg_writer.cc
  src/svg_writer.h
  src/hand_rig.cc
  src/finger_phalanges.cc
  src/rest_correction.cc
  src/generator.cc
  src/generator_internal.h
  src/generator_gestures.cc
  src/generator_arm.cc
  src/store.cc
  src/store_schema.cc
  src/store_takes.cc
  src/store_segments.cc
  src/store_models.cc
  src/store_inspection.cc
  src/store_index_state.cc
  src/store_impl.h
  src/sqlite_statement.h
  src/schema_migrations.h
  src/sha256.cc
  src/crc32c.cc
  src/crc32c.h
  src/byte_codec.h
  src/mapped_file.cc
  src/mapped_file.h
  src/phase_index.cc
  src/phase_index_check_record.cc
  src/phase_index_check_record.h
  src/phase_index_build.cc
  src/phase_index_exact.cc
  src/phase_index_exact.h
  src/phase_index_flann.cc
  src/phase_index_flann.h
  src/phase_index_format.cc
  src/phase_index_format.h
  src/phase_index_impl.h
  src/import.cc
  src/labels.cc
  src/rbm.cc
  src/rbm_sampling.cc
  src/rbm_sampling.h
  src/metric.cc
  src/metric_triplets.cc
  src/model_selection.cc
  src/model_spec.cc
  src/model.cc
  src/evaluation.cc
  src/evaluation_data.cc
  src/evaluation_configurations.cc
  src/evaluation_report.cc
  src/evaluation_run.cc
  src/synthesis.cc
  src/synthesis_options.cc
  src/synthesis_align.cc
  src/synthesis_attach.cc
  src/synthesis_track.cc
  src/synthesis_warp.cc
  src/synthesis_internal.h
  src/finger_retarget.cc
  src/finger_motion.cc
  src/finger_evaluation.cc
  src/finger_evaluation_metrics.cc
  src/finger_evaluation_methods.cc
  src/finger_evaluation_report.cc
  src/finger_evaluation_rerank.cc
  src/finger_evaluation_takes.cc
  src/finger_evaluation_internal.h
  src/finger_tradeoff.cc
  src/verify.cc
  src/within_set_regression.cc
  src/indexing.cc
  src/query.cc
  src/query_batch.cc
  src/finger_filler.cc
  src/query_json.cc
  src/learning_codec.h
  src/learning_random.h
  src/json_writer.cc
  src/json_writer.h
  src/settings_text.cc
  src/settings_text.h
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
  ${PROJECT_SOURCE_DIR}/schemas/0006_gesture_instances.sql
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
  set_source_files_properties(src/rbm_sampling.cc PROPERTIES COMPILE_OPTIONS
                              "-fvect-cost-model=dynamic")
endif()

# Installation and the exported CMake package: find_package(motiondb) + motiondb::motiondb.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS motiondb EXPORT motiondbTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/motiondb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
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
