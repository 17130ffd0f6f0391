cmake_minimum_required(VERSION 3.16)
project(hull_modelling)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)
# scripts/ holds developer scripts (setup, test, run), not package executables.
#catkin_lint: ignore uninstalled_script

find_package(catkin REQUIRED COMPONENTS
  diagnostic_msgs
  diagnostic_updater
  geometry_msgs
  message_generation
  nav_msgs
  rosbag
  roscpp
  sensor_msgs
  shape_msgs
  std_msgs
  std_srvs
  tf2_eigen
  tf2_msgs
  tf2_ros
  visualization_msgs
)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(embree 3 REQUIRED)
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
endif()

add_message_files(FILES
  DefectReport.msg
  MarkerDetection.msg
  MarkerDetectionArray.msg
  PingInfo.msg
  ProjectedSonarImage.msg
  ScaleEstimate.msg
  SonarImageData.msg
)
add_service_files(FILES
  SaveFile.srv
)
generate_messages(DEPENDENCIES geometry_msgs std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES hull_modelling_common hull_modelling_ros
  CATKIN_DEPENDS diagnostic_msgs diagnostic_updater geometry_msgs message_runtime nav_msgs roscpp
    rosbag sensor_msgs shape_msgs std_msgs std_srvs tf2_eigen tf2_msgs tf2_ros visualization_msgs
  DEPENDS EIGEN3
)

# ---------------------------------------------------------------------------
# Helpers.

# The core libraries must not include ROS headers; catkin_lint asks for the
# directory-wide include path, so that rule is kept by review, not by CMake.
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})

# Targets that use ROS get the catkin libraries and the generated messages.
# An optional second argument is the link scope (for targets linked by keyword).
function(hull_modelling_use_ros target)
  target_link_libraries(${target} ${ARGN} ${catkin_LIBRARIES})
  add_dependencies(${target} ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})
endfunction()

# hull_modelling_add_executable(NAME SOURCES... LIBS libs...): a node or tool,
# linked with ROS, installed, reachable as 'scripts/run NAME'.
function(hull_modelling_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  hull_modelling_use_ros(${name} PRIVATE)
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endfunction()

# Recorded sensor data shared beside the repository; tests skip when absent.
set(HULL_MODELLING_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data"
    CACHE PATH "Folder of the shared sensor recordings used by tests")

# hull_modelling_add_test(NAME [ROS] SOURCES... LIBS libs...): a gtest.
function(hull_modelling_add_test name)
  if(NOT CATKIN_ENABLE_TESTING)
    return()
  endif()
  cmake_parse_arguments(ARG "ROS" "" "SOURCES;LIBS" ${ARGN})
  catkin_add_gtest(${name} ${ARG_SOURCES} test/test_main.cpp)
  target_include_directories(${name} PRIVATE test)
  target_link_libraries(${name} ${ARG_LIBS})
  if(ARG_ROS)
    hull_modelling_use_ros(${name})
  endif()
  target_compile_definitions(${name} PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
endfunction()

# hull_modelling_add_benchmark(NAME SOURCES... LIBS libs...): bench_NAME, built
# only by the 'benchmarks' target (scripts/bench), never by a plain build.
add_custom_target(benchmarks)
function(hull_modelling_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(bench_${name} EXCLUDE_FROM_ALL ${ARG_SOURCES})
  target_include_directories(bench_${name} PRIVATE bench)
  target_link_libraries(bench_${name} PRIVATE ${ARG_LIBS})
  set_target_properties(bench_${name} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  add_dependencies(benchmarks bench_${name})
endfunction()
# Fuzz targets (fuzz_NAME, clang with -fsanitize=fuzzer) are built by 'fuzzers'.
add_custom_target(fuzzers)

install(DIRECTORY include/${PROJECT_NAME}/
  DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION}
)

# ---------------------------------------------------------------------------
# --- module: common (ROS-free core shared by every module)
add_library(hull_modelling_common
  src/common/atomic_file.cpp
  src/common/cloud_io.cpp
  src/common/file_path.cpp
  src/common/pcd_io.cpp
  src/common/ply_io.cpp
  src/common/point_cloud.cpp
  src/common/point_fields.cpp
  src/common/progress.cpp
  src/common/timing.cpp
  src/common/json.cpp
  src/common/trajectory.cpp
  src/common/trajectory_eval.cpp
)
target_include_directories(hull_modelling_common PUBLIC include)
target_link_libraries(hull_modelling_common PUBLIC Eigen3::Eigen)

hull_modelling_add_test(test_common
  SOURCES
    test/unit/common/test_atomic_file.cpp
    test/unit/common/test_pcd_io.cpp
    test/unit/common/test_ply_io.cpp
    test/unit/common/test_point_fields.cpp
    test/unit/common/test_progress_timing.cpp
    test/unit/common/test_trajectory.cpp
    test/unit/common/test_work_slot.cpp
  LIBS hull_modelling_common Threads::Threads)

hull_modelling_add_benchmark(common SOURCES bench/bench_common.cpp LIBS hull_modelling_common)
hull_modelling_add_executable(evaluate_trajectory
  SOURCES src/tools/evaluate_trajectory.cpp
  LIBS hull_modelling_common CLI11::CLI11)
hull_modelling_add_test(test_evaluate_trajectory_tool
  SOURCES test/integration/test_evaluate_trajectory_tool.cpp
  LIBS hull_modelling_common)
if(TARGET test_evaluate_trajectory_tool)
  target_compile_definitions(test_evaluate_trajectory_tool PRIVATE
    EVALUATE_TRAJECTORY_EXE="$<TARGET_FILE:evaluate_trajectory>")
  add_dependencies(test_evaluate_trajectory_tool evaluate_trajectory)
endif()

# --- module: ros (conversions between core types and messages)
add_library(hull_modelling_ros
  src/ros/footprint_conversions.cpp
  src/ros/image_conversions.cpp
  src/ros/mesh_conversions.cpp
  src/ros/point_cloud_conversions.cpp
  src/ros/sonar_conversions.cpp
)
target_include_directories(hull_modelling_ros PUBLIC include)
target_link_libraries(hull_modelling_ros PUBLIC hull_modelling_common hull_modelling_tsdf
  hull_modelling_frames hull_modelling_sonar PRIVATE hull_modelling_mesh opencv_core
  opencv_imgcodecs opencv_imgproc)
hull_modelling_use_ros(hull_modelling_ros PUBLIC)

hull_modelling_add_test(test_ros_conversions ROS
  SOURCES
    test/unit/ros/test_feature_conversions.cpp
    test/unit/ros/test_footprint_conversions.cpp
    test/unit/ros/test_image_conversions.cpp
    test/unit/ros/test_mesh_conversions.cpp
    test/unit/ros/test_point_cloud_conversions.cpp
    test/unit/ros/test_sonar_conversions.cpp
  LIBS hull_modelling_ros opencv_core opencv_imgcodecs)

install(TARGETS hull_modelling_common hull_modelling_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# --- module: sim (synthetic worlds and sensors with ground truth)
find_package(apriltag REQUIRED)
# Debian splits image_u8 and friends out of libapriltag into libapriltag-utils.
find_library(APRILTAG_UTILS_LIBRARY NAMES apriltag-utils)
if(NOT APRILTAG_UTILS_LIBRARY)
  set(APRILTAG_UTILS_LIBRARY "")
endif()
add_library(hull_modelling_sim
  src/sim/camera.cpp
  src/sim/leica_survey.cpp
  src/sim/lidar.cpp
  src/sim/motion.cpp
  src/sim/ray_caster.cpp
  src/sim/sonar.cpp
  src/sim/survey.cpp
  src/sim/world.cpp
)
target_include_directories(hull_modelling_sim PUBLIC include)
target_link_libraries(hull_modelling_sim PUBLIC hull_modelling_common hull_modelling_leica
  PRIVATE hull_modelling_mesh embree apriltag::apriltag ${APRILTAG_UTILS_LIBRARY})
install(TARGETS hull_modelling_sim
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

hull_modelling_add_test(test_sim
  SOURCES
    test/unit/sim/test_camera.cpp
    test/unit/sim/test_leica_survey.cpp
    test/unit/sim/test_lidar.cpp
    test/unit/sim/test_motion.cpp
    test/unit/sim/test_sonar.cpp
    test/unit/sim/test_world.cpp
  LIBS hull_modelling_sim hull_modelling_mesh apriltag::apriltag ${APRILTAG_UTILS_LIBRARY})
add_library(hull_modelling_sim_ros src/ros/survey_writer.cpp)
target_link_libraries(hull_modelling_sim_ros PUBLIC hull_modelling_sim hull_modelling_ros)
hull_modelling_use_ros(hull_modelling_sim_ros PUBLIC)
install(TARGETS hull_modelling_sim_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_executable(simulate_survey
  SOURCES src/tools/simulate_survey.cpp
  LIBS hull_modelling_sim_ros CLI11::CLI11)
hull_modelling_add_test(test_simulate_survey ROS
  SOURCES test/integration/test_simulate_survey.cpp
  LIBS hull_modelling_sim_ros)
if(TARGET test_simulate_survey)
  target_compile_definitions(test_simulate_survey PRIVATE
    SIMULATE_SURVEY_EXE="$<TARGET_FILE:simulate_survey>")
  add_dependencies(test_simulate_survey simulate_survey)
endif()
hull_modelling_add_benchmark(sim SOURCES bench/bench_sim.cpp LIBS hull_modelling_sim_ros)
# --- end of module: sim

# --- module: odometry (LiDAR-only edge odometry)
find_package(Ceres REQUIRED)
add_library(hull_modelling_odometry
  src/odometry/edge_map.cpp
  src/odometry/features.cpp
  src/odometry/lidar_odometry.cpp
)
target_include_directories(hull_modelling_odometry PUBLIC include)
target_link_libraries(hull_modelling_odometry PUBLIC hull_modelling_common PRIVATE Ceres::ceres)
install(TARGETS hull_modelling_odometry
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_odometry
  SOURCES
    test/unit/odometry/test_features.cpp
    test/unit/odometry/test_lidar_odometry.cpp
    test/unit/odometry/test_map_consistency.cpp
  LIBS hull_modelling_odometry hull_modelling_sim)
hull_modelling_add_benchmark(odometry SOURCES bench/bench_odometry.cpp
  LIBS hull_modelling_odometry hull_modelling_sim)
hull_modelling_add_test(test_odometry_real ROS
  SOURCES test/unit/odometry/test_odometry_real_data.cpp
  LIBS hull_modelling_odometry hull_modelling_ros)

# lidar_odometry node, offline_model tool and their tests.
hull_modelling_add_executable(lidar_odometry
  SOURCES src/nodes/lidar_odometry_node.cpp
  LIBS hull_modelling_odometry hull_modelling_ros)
hull_modelling_add_executable(offline_model
  SOURCES src/tools/offline_model.cpp src/tools/offline_sonar.cpp src/tools/offline_auv.cpp
    src/tools/offline_footprints.cpp
  LIBS hull_modelling_odometry hull_modelling_tsdf hull_modelling_mesh hull_modelling_ros
    hull_modelling_frames hull_modelling_sonar hull_modelling_fusion CLI11::CLI11)
hull_modelling_add_test(test_offline_model ROS
  SOURCES test/integration/test_offline_model.cpp
  LIBS hull_modelling_sim_ros hull_modelling_tsdf hull_modelling_frames hull_modelling_mesh
    opencv_core opencv_calib3d opencv_imgcodecs)
if(TARGET test_offline_model)
  target_compile_definitions(test_offline_model PRIVATE
    OFFLINE_MODEL_EXE="$<TARGET_FILE:offline_model>")
  add_dependencies(test_offline_model offline_model)
endif()
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_lidar_odometry_node test/integration/lidar_odometry.test
    test/integration/test_lidar_odometry_node.cpp)
  target_include_directories(test_lidar_odometry_node PRIVATE test)
  target_compile_definitions(test_lidar_odometry_node PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
  target_link_libraries(test_lidar_odometry_node hull_modelling_sim hull_modelling_ros)
  hull_modelling_use_ros(test_lidar_odometry_node)
  add_dependencies(test_lidar_odometry_node lidar_odometry)
endif()
# --- end of module: odometry

# --- module: tsdf (TSDF layer, integration, ICP, ESDF, marching cubes)
add_library(hull_modelling_tsdf
  src/tsdf/layer.cpp
  src/tsdf/mesher.cpp
  src/tsdf/deskew.cpp
  src/tsdf/integrator.cpp
  src/tsdf/io.cpp
  src/tsdf/icp.cpp
  src/tsdf/esdf.cpp
)
target_include_directories(hull_modelling_tsdf PUBLIC include)
target_link_libraries(hull_modelling_tsdf PUBLIC hull_modelling_common)
install(TARGETS hull_modelling_tsdf
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_tsdf
  SOURCES
    test/unit/tsdf/test_layer.cpp
    test/unit/tsdf/test_mesher.cpp
    test/unit/tsdf/test_integrator.cpp
    test/unit/tsdf/test_icp.cpp
    test/unit/tsdf/test_esdf.cpp
    test/unit/tsdf/test_range_completeness.cpp
  LIBS hull_modelling_tsdf)
if(TARGET test_tsdf)
  # test_icp, test_range_completeness: simulated surveys, meshes against the truth.
  target_link_libraries(test_tsdf hull_modelling_sim hull_modelling_mesh)
endif()
hull_modelling_add_benchmark(tsdf_icp
  SOURCES bench/bench_tsdf_icp.cpp
  LIBS hull_modelling_tsdf hull_modelling_odometry hull_modelling_sim hull_modelling_mesh)
hull_modelling_add_benchmark(tsdf
  SOURCES bench/bench_tsdf.cpp
  LIBS hull_modelling_tsdf hull_modelling_sim hull_modelling_mesh)
hull_modelling_add_benchmark(mesher SOURCES bench/bench_mesher.cpp LIBS hull_modelling_tsdf)
hull_modelling_add_benchmark(esdf SOURCES bench/bench_esdf.cpp LIBS hull_modelling_tsdf hull_modelling_sim)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc calib3d aruco)
hull_modelling_add_test(test_tsdf_livingroom
  SOURCES test/unit/tsdf/test_livingroom.cpp
  LIBS hull_modelling_tsdf hull_modelling_mesh opencv_core opencv_imgcodecs)
# --- end of module: tsdf

# --- module: mesh (refinement and model comparison)
add_library(hull_modelling_mesh
  src/mesh/align.cpp
  src/mesh/closest_point.cpp
  src/mesh/compare.cpp
  src/mesh/colour.cpp
  src/mesh/completeness.cpp
  src/mesh/ray_query.cpp
  src/mesh/refine.cpp
)
target_include_directories(hull_modelling_mesh PUBLIC include)
# Refinement: CGAL Polygon Mesh Processing, used in src/mesh/refine.cpp only (fairing needs Eigen).
find_package(CGAL REQUIRED)
set_source_files_properties(src/mesh/refine.cpp PROPERTIES COMPILE_DEFINITIONS CGAL_EIGEN3_ENABLED)
target_link_libraries(hull_modelling_mesh PRIVATE CGAL::CGAL)
target_link_libraries(hull_modelling_mesh PUBLIC hull_modelling_common PRIVATE embree Threads::Threads)
install(TARGETS hull_modelling_mesh
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_mesh
  SOURCES
    test/unit/mesh/test_align.cpp
    test/unit/mesh/test_closest_point.cpp
    test/unit/mesh/test_compare.cpp
    test/unit/mesh/test_completeness.cpp
    test/unit/mesh/test_ray_query.cpp
    test/unit/mesh/test_refine.cpp
  LIBS hull_modelling_mesh)
hull_modelling_add_executable(refine_mesh
  SOURCES src/tools/refine_mesh.cpp
  LIBS hull_modelling_mesh CLI11::CLI11)
hull_modelling_add_test(test_refine_mesh_tool
  SOURCES test/integration/test_refine_mesh_tool.cpp
  LIBS hull_modelling_mesh)
if(TARGET test_refine_mesh_tool)
  target_compile_definitions(test_refine_mesh_tool PRIVATE
    REFINE_MESH_EXE="$<TARGET_FILE:refine_mesh>")
  add_dependencies(test_refine_mesh_tool refine_mesh)
endif()
hull_modelling_add_benchmark(refine SOURCES bench/bench_refine.cpp
  LIBS hull_modelling_mesh hull_modelling_tsdf)
# Model comparison: compare_models tool, its test and benchmark.
if(TARGET test_mesh)
  target_link_libraries(test_mesh hull_modelling_sim)  # test_align: simulated hull
endif()
hull_modelling_add_executable(compare_models
  SOURCES src/tools/compare_models.cpp
  LIBS hull_modelling_mesh hull_modelling_leica CLI11::CLI11)
hull_modelling_add_test(test_compare_models_tool
  SOURCES test/integration/test_compare_models_tool.cpp
  LIBS hull_modelling_mesh hull_modelling_sim)
if(TARGET test_compare_models_tool)
  target_compile_definitions(test_compare_models_tool PRIVATE
    COMPARE_MODELS_EXE="$<TARGET_FILE:compare_models>")
  add_dependencies(test_compare_models_tool compare_models)
endif()
hull_modelling_add_benchmark(compare SOURCES bench/bench_compare.cpp
  LIBS hull_modelling_mesh hull_modelling_sim)
# --- end of module: mesh

# --- module: tsdf_mapper node (ROS wrapper of the tsdf module)
hull_modelling_add_executable(tsdf_mapper
  SOURCES src/nodes/tsdf_mapper_node.cpp
  LIBS hull_modelling_tsdf hull_modelling_mesh hull_modelling_ros)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_tsdf_mapper_node test/integration/tsdf_mapper.test
    test/integration/test_tsdf_mapper_node.cpp)
  target_include_directories(test_tsdf_mapper_node PRIVATE test)
  target_compile_definitions(test_tsdf_mapper_node PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
  target_link_libraries(test_tsdf_mapper_node hull_modelling_sim_ros hull_modelling_mesh
    hull_modelling_tsdf)
  hull_modelling_use_ros(test_tsdf_mapper_node)
  add_dependencies(test_tsdf_mapper_node tsdf_mapper)
endif()
# --- end of module: tsdf_mapper node

# --- module: leica
find_package(tinyxml2 REQUIRED)
add_library(hull_modelling_leica
  src/leica/conversion.cpp
  src/leica/export.cpp
  src/leica/export_reader.cpp
  src/leica/export_writer.cpp
  src/leica/mapped_file.cpp
  src/leica/sdb.cpp
)
target_include_directories(hull_modelling_leica PUBLIC include)
target_link_libraries(hull_modelling_leica
  PUBLIC hull_modelling_common PRIVATE tinyxml2::tinyxml2 Threads::Threads)

hull_modelling_add_test(test_leica
  SOURCES
    test/unit/leica/test_conversion.cpp
    test/unit/leica/test_export.cpp
    test/unit/leica/test_fuzz_leica.cpp
    test/unit/leica/test_leica_export_tool.cpp
    test/unit/leica/test_sdb.cpp
    fuzz/fuzz_leica.cpp
  LIBS hull_modelling_leica)

hull_modelling_add_executable(leica_export
  SOURCES src/tools/leica_export.cpp
  LIBS hull_modelling_leica CLI11::CLI11)
if(TARGET test_leica)
  add_dependencies(test_leica leica_export)
  target_compile_definitions(test_leica PRIVATE
    LEICA_EXPORT_EXE="$<TARGET_FILE:leica_export>"
    LEICA_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus/leica"
    LEICA_FUZZ_EXE="${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/fuzz_leica")
endif()

# fuzz_leica: libFuzzer over the SDB and XML readers, compiled by clang with
# -fsanitize=fuzzer,address,undefined; built only by the 'fuzzers' target, which
# also seeds the corpus folder that scripts/bench --fuzz uses.
find_program(HULL_MODELLING_CLANGXX NAMES clang++ clang++-14)
if(HULL_MODELLING_CLANGXX)
  set(leica_fuzz_sources
    fuzz/fuzz_leica.cpp
    src/common/atomic_file.cpp
    src/common/file_path.cpp
    src/common/point_cloud.cpp
    src/leica/conversion.cpp
    src/leica/export.cpp
    src/leica/export_reader.cpp
    src/leica/export_writer.cpp
    src/leica/mapped_file.cpp
    src/leica/sdb.cpp
  )
  list(TRANSFORM leica_fuzz_sources PREPEND "${PROJECT_SOURCE_DIR}/")
  file(GLOB leica_fuzz_headers "${PROJECT_SOURCE_DIR}/include/hull_modelling/leica/*.h"
    "${PROJECT_SOURCE_DIR}/src/leica/*.h")
  set(leica_fuzz_exe "${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/fuzz_leica")
  add_custom_command(OUTPUT "${leica_fuzz_exe}"
    COMMAND "${HULL_MODELLING_CLANGXX}" -std=c++17 -O1 -g -fno-omit-frame-pointer
      -fsanitize=fuzzer,address,undefined "-I${PROJECT_SOURCE_DIR}/include"
      -isystem "${EIGEN3_INCLUDE_DIRS}" ${leica_fuzz_sources} -ltinyxml2 -pthread
      -o "${leica_fuzz_exe}"
    COMMAND "${CMAKE_COMMAND}" -E make_directory "${CMAKE_BINARY_DIR}/fuzz_corpus/leica"
    COMMAND "${CMAKE_COMMAND}" -E copy_directory "${PROJECT_SOURCE_DIR}/fuzz/corpus/leica"
      "${CMAKE_BINARY_DIR}/fuzz_corpus/leica"
    DEPENDS ${leica_fuzz_sources} ${leica_fuzz_headers}
    COMMENT "Building the libFuzzer target fuzz_leica with clang"
    VERBATIM)
  add_custom_target(fuzz_leica DEPENDS "${leica_fuzz_exe}")
  add_dependencies(fuzzers fuzz_leica)
endif()

hull_modelling_add_executable(leica_publisher
  SOURCES src/nodes/leica_publisher_node.cpp
  LIBS hull_modelling_leica hull_modelling_ros)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_leica_publisher test/unit/leica/leica_publisher.test
    test/unit/leica/test_leica_publisher.cpp)
  target_link_libraries(test_leica_publisher hull_modelling_ros)
  hull_modelling_use_ros(test_leica_publisher)
  add_dependencies(test_leica_publisher leica_publisher)
endif()

hull_modelling_add_benchmark(leica SOURCES bench/bench_leica.cpp LIBS hull_modelling_leica)

install(TARGETS hull_modelling_leica
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})


# --- module: frames (markers, the bundle's pose, the alignment hull <- odom)
# OpenCV (core imgproc calib3d aruco) is found once, with the tsdf module.
add_library(hull_modelling_frames
  src/frames/alignment.cpp
  src/frames/camera_model.cpp
  src/frames/coverage.cpp
  src/frames/footprints.cpp
  src/frames/marker_detector.cpp
  src/frames/marker_frame.cpp
  src/frames/marker_pose.cpp
)
target_include_directories(hull_modelling_frames PUBLIC include)
target_link_libraries(hull_modelling_frames PUBLIC hull_modelling_common hull_modelling_mesh
  PRIVATE apriltag::apriltag opencv_core opencv_imgproc opencv_calib3d opencv_aruco)
install(TARGETS hull_modelling_frames
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_frames
  SOURCES
    test/unit/frames/test_marker_detector.cpp
    test/unit/frames/test_marker_pose.cpp
    test/unit/frames/test_alignment.cpp
    test/unit/frames/test_coverage.cpp
    test/unit/frames/test_footprints.cpp
  LIBS hull_modelling_frames hull_modelling_sim opencv_core opencv_imgproc opencv_aruco
    apriltag::apriltag ${APRILTAG_UTILS_LIBRARY})
hull_modelling_add_benchmark(frames SOURCES bench/bench_frames.cpp
  LIBS hull_modelling_frames hull_modelling_sim)
hull_modelling_add_benchmark(footprints SOURCES bench/bench_footprints.cpp
  LIBS hull_modelling_frames hull_modelling_sim)
hull_modelling_add_executable(marker_frame
  SOURCES src/nodes/marker_frame_node.cpp
  LIBS hull_modelling_frames hull_modelling_ros)
hull_modelling_add_executable(image_footprints
  SOURCES src/nodes/image_footprints_node.cpp
  LIBS hull_modelling_frames hull_modelling_tsdf hull_modelling_ros)
hull_modelling_add_executable(goal_translator
  SOURCES src/nodes/goal_translator_node.cpp
  LIBS hull_modelling_frames)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_marker_frame_node test/integration/marker_frame.test
    test/integration/test_marker_frame_node.cpp)
  target_include_directories(test_marker_frame_node PRIVATE test)
  target_link_libraries(test_marker_frame_node hull_modelling_frames hull_modelling_sim
    opencv_core opencv_calib3d)
  hull_modelling_use_ros(test_marker_frame_node)
  add_dependencies(test_marker_frame_node marker_frame goal_translator)
  add_rostest_gtest(test_image_footprints_node test/integration/image_footprints.test
    test/integration/test_image_footprints_node.cpp)
  target_include_directories(test_image_footprints_node PRIVATE test src/nodes)
  target_compile_definitions(test_image_footprints_node PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
  target_link_libraries(test_image_footprints_node hull_modelling_sim_ros hull_modelling_frames
    hull_modelling_ros opencv_core opencv_imgcodecs)
  hull_modelling_use_ros(test_image_footprints_node)
  add_dependencies(test_image_footprints_node image_footprints)
endif()
# --- end of module: frames


# --- module: sonar (the returns of a ping, the inspection map)
find_package(octomap REQUIRED)
add_library(hull_modelling_sonar
  src/sonar/cfar.cpp
  src/sonar/detector.cpp
  src/sonar/inspection_map.cpp
  src/sonar/oculus.cpp
  src/sonar/ping.cpp
  src/sonar/sonar_mapper.cpp
)
target_include_directories(hull_modelling_sonar PUBLIC include)
target_include_directories(hull_modelling_sonar SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(hull_modelling_sonar PUBLIC hull_modelling_common PRIVATE ${OCTOMAP_LIBRARIES})
# The decoding loops vectorise only when comparisons may not trap (no FP
# exceptions are enabled anywhere in the package).
set_source_files_properties(src/sonar/ping.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
install(TARGETS hull_modelling_sonar
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_sonar
  SOURCES
    test/unit/sonar/test_cfar.cpp
    test/unit/sonar/test_ping.cpp
    test/unit/sonar/test_detector.cpp
    test/unit/sonar/test_inspection_map.cpp
    test/unit/sonar/test_sonar_mapper.cpp
  LIBS hull_modelling_sonar hull_modelling_sim ${OCTOMAP_LIBRARIES})
if(TARGET test_sonar)
  target_include_directories(test_sonar SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
endif()
hull_modelling_add_benchmark(sonar SOURCES bench/bench_sonar.cpp
  LIBS hull_modelling_sonar hull_modelling_sim hull_modelling_mesh)
hull_modelling_add_executable(sonar_mapper
  SOURCES src/nodes/sonar_mapper_node.cpp
  LIBS hull_modelling_sonar hull_modelling_ros)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_sonar_mapper_node test/integration/sonar_mapper.test
    test/integration/test_sonar_mapper_node.cpp)
  target_include_directories(test_sonar_mapper_node PRIVATE test)
  target_compile_definitions(test_sonar_mapper_node PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
  target_include_directories(test_sonar_mapper_node SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(test_sonar_mapper_node hull_modelling_sim_ros hull_modelling_mesh
    ${OCTOMAP_LIBRARIES})
  hull_modelling_use_ros(test_sonar_mapper_node)
  add_dependencies(test_sonar_mapper_node sonar_mapper)
endif()
if(TARGET test_offline_model)
  # It reads the inspection map that offline_model --pipeline sonar writes.
  target_include_directories(test_offline_model SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(test_offline_model ${OCTOMAP_LIBRARIES})
endif()
# --- end of module: sonar

# --- module: fusion (the sonar's scale for monocular visual odometry)
add_library(hull_modelling_fusion
  src/fusion/beam_projection.cpp
  src/fusion/mono_odometry.cpp
  src/fusion/scale_estimator.cpp
  src/fusion/sonar_camera_scale.cpp
)
target_include_directories(hull_modelling_fusion PUBLIC include)
target_link_libraries(hull_modelling_fusion PUBLIC hull_modelling_frames hull_modelling_sonar
  PRIVATE Ceres::ceres opencv_core opencv_imgproc opencv_features2d opencv_calib3d)
install(TARGETS hull_modelling_fusion
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
hull_modelling_add_test(test_fusion
  SOURCES
    test/unit/fusion/test_beam_projection.cpp
    test/unit/fusion/test_mono_odometry.cpp
    test/unit/fusion/test_scale_estimator.cpp
  LIBS hull_modelling_fusion hull_modelling_sim)
hull_modelling_add_benchmark(fusion SOURCES bench/bench_fusion.cpp
  LIBS hull_modelling_fusion hull_modelling_sim)
hull_modelling_add_executable(mono_odometry
  SOURCES src/nodes/mono_odometry_node.cpp
  LIBS hull_modelling_fusion hull_modelling_ros)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_mono_odometry_node test/integration/mono_odometry.test
    test/integration/test_mono_odometry_node.cpp)
  target_include_directories(test_mono_odometry_node PRIVATE test)
  target_link_libraries(test_mono_odometry_node hull_modelling_sim_ros hull_modelling_fusion
    hull_modelling_ros)
  hull_modelling_use_ros(test_mono_odometry_node)
  add_dependencies(test_mono_odometry_node mono_odometry)
endif()
hull_modelling_add_executable(sonar_camera_scale
  SOURCES src/nodes/sonar_camera_scale_node.cpp
  LIBS hull_modelling_fusion hull_modelling_ros)
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_sonar_camera_scale_node test/integration/sonar_camera_scale.test
    test/integration/test_sonar_camera_scale_node.cpp)
  target_include_directories(test_sonar_camera_scale_node PRIVATE test)
  target_link_libraries(test_sonar_camera_scale_node hull_modelling_sim_ros
    hull_modelling_fusion hull_modelling_ros)
  hull_modelling_use_ros(test_sonar_camera_scale_node)
  add_dependencies(test_sonar_camera_scale_node mono_odometry sonar_camera_scale)
endif()
# --- end of module: fusion

# --- the replay of a simulated MAV bag through the nodes (README, "Replaying a bag")
if(CATKIN_ENABLE_TESTING)
  add_rostest_gtest(test_replay test/integration/replay.test test/integration/test_replay.cpp)
  target_include_directories(test_replay PRIVATE test)
  target_compile_definitions(test_replay PRIVATE
    HULL_MODELLING_DATA_DIR="${HULL_MODELLING_DATA_DIR}")
  target_link_libraries(test_replay hull_modelling_sim_ros hull_modelling_mesh)
  hull_modelling_use_ros(test_replay)
  add_dependencies(test_replay lidar_odometry marker_frame tsdf_mapper)
endif()
