add_library(motiondb
  src/error.cc
  src/motion.cc
  src/bvh.cc
  src/asf_amc.cc
  src/kinematics.cc
  src/hand_rig.cc
  src/generator.cc
  src/store.cc
  src/sqlite_statement.h
  src/sha256.cc
  src/sha256.h
  src/import.cc
)
add_library(motiondb::motiondb ALIAS motiondb)
target_include_directories(motiondb PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_compile_definitions(motiondb PRIVATE
  MOTIONDB_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(motiondb
  PUBLIC Eigen3::Eigen
  PRIVATE motiondb_warnings SQLite::SQLite3 flann::flann_cpp PkgConfig::LZ4 OpenMP::OpenMP_CXX
          Threads::Threads)
set_target_properties(motiondb PROPERTIES POSITION_INDEPENDENT_CODE ON)
