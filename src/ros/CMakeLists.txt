# ROS adapters: both nodelets (one plugin library) and the offline runner. Included by the
# top-level CMakeLists.txt in catkin mode, after catkin_package() and the core library.
include_directories(${catkin_INCLUDE_DIRS} ${CATKIN_DEVEL_PREFIX}/include)

# Shared by the nodelets and the offline runner: parameter source, conversions, adapter options,
# the pipeline configuration and the offline data readers.
set(MONO_MSCKF_ROS_COMMON_SOURCES
  ${PROJECT_SOURCE_DIR}/src/ros/ros_param_source.cpp
  ${PROJECT_SOURCE_DIR}/src/ros/adapter_options.cpp
  ${PROJECT_SOURCE_DIR}/src/ros/conversions.cpp
  ${PROJECT_SOURCE_DIR}/src/ros/imu_stream_check.cpp
  ${PROJECT_SOURCE_DIR}/src/ros/imu_intake.cpp)

# The adapters need the front-end and the estimator implementations (issues 3 and 4); until both
# are in the tree only the messages and the common code are built.
if(EXISTS ${PROJECT_SOURCE_DIR}/include/mono_msckf/core/frontend/frontend.h
   AND EXISTS ${PROJECT_SOURCE_DIR}/include/mono_msckf/core/estimator_options.h)
  set(MONO_MSCKF_HAVE_PIPELINE ON)
else()
  set(MONO_MSCKF_HAVE_PIPELINE OFF)
  message(WARNING "mono_msckf: front-end or estimator headers missing: nodelets and offline runner not built")
endif()

if(MONO_MSCKF_HAVE_PIPELINE)
  list(APPEND MONO_MSCKF_ROS_COMMON_SOURCES
    ${PROJECT_SOURCE_DIR}/src/ros/sequence_reader.cpp
    ${PROJECT_SOURCE_DIR}/src/ros/png_gray.cpp
    ${PROJECT_SOURCE_DIR}/src/ros/png_unfilter.cpp
    ${PROJECT_SOURCE_DIR}/src/ros/trajectory_writer.cpp)
endif()

add_library(mono_msckf_ros_common STATIC ${MONO_MSCKF_ROS_COMMON_SOURCES})
target_link_libraries(mono_msckf_ros_common mono_msckf_core ${catkin_LIBRARIES})

# libdeflate (optional; scripts/setup.sh installs libdeflate-dev): the offline runner's fast PNG
# decoding of ASL folders (ros/png_gray.h). Without it those PNGs go through cv::imread.
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h)
find_library(LIBDEFLATE_LIBRARY deflate)
if(LIBDEFLATE_INCLUDE_DIR AND LIBDEFLATE_LIBRARY)
  message(STATUS "mono_msckf: libdeflate found (${LIBDEFLATE_LIBRARY}): fast PNG decoding of ASL folders")
  # Public: test_png_gray writes its PNGs with libdeflate too.
  target_include_directories(mono_msckf_ros_common SYSTEM PUBLIC ${LIBDEFLATE_INCLUDE_DIR})
  target_compile_definitions(mono_msckf_ros_common PUBLIC MONO_MSCKF_HAVE_LIBDEFLATE)
  target_link_libraries(mono_msckf_ros_common ${LIBDEFLATE_LIBRARY})
else()
  message(STATUS "mono_msckf: libdeflate not found: ASL folders' PNGs are decoded by cv::imread (slower)")
endif()
add_dependencies(mono_msckf_ros_common ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

if(MONO_MSCKF_HAVE_PIPELINE)
  # Both nodelets in one plugin library (exported by nodelets.xml).
  add_library(mono_msckf_nodelets
    ${PROJECT_SOURCE_DIR}/src/ros/image_processor_nodelet.cpp
    ${PROJECT_SOURCE_DIR}/src/ros/msckf_nodelet.cpp)
  target_link_libraries(mono_msckf_nodelets mono_msckf_ros_common mono_msckf_core ${catkin_LIBRARIES})
  add_dependencies(mono_msckf_nodelets ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

  # Offline runner: bag or ASL folder in, trajectory and timing out, no roscore.
  add_executable(offline ${PROJECT_SOURCE_DIR}/src/ros/offline_main.cpp)
  target_link_libraries(offline mono_msckf_ros_common mono_msckf_core ${catkin_LIBRARIES} Threads::Threads)
  add_dependencies(offline ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
  set_target_properties(offline PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${MONO_MSCKF_BIN_DIR})
  target_compile_definitions(offline PRIVATE MONO_MSCKF_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/euroc.yaml")

  install(TARGETS mono_msckf_nodelets offline mono_msckf_core ${MONO_MSCKF_KERNEL_LIBRARIES}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

install(FILES ${PROJECT_SOURCE_DIR}/nodelets.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/launch ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/rviz
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION} OPTIONAL)

# Benchmarks of the adapters' helpers (bench/ros/bench_*.cpp), beside the core's in bench/.
if(MONO_MSCKF_BUILD_TESTS AND MONO_MSCKF_HAVE_PIPELINE)
  file(GLOB ADAPTER_BENCHES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/ros/bench_*.cpp)
  foreach(bench_src ${ADAPTER_BENCHES})
    get_filename_component(bench_name ${bench_src} NAME_WE)
    add_executable(${bench_name} ${bench_src})
    target_link_libraries(${bench_name} mono_msckf_ros_common mono_msckf_test_support)
    set_target_properties(${bench_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  endforeach()
endif()

# ROS-free unit tests of the adapters' helpers and of the offline chain (run by ctest with the core
# tests): every test/ros/test_*.cpp.
file(GLOB ADAPTER_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/ros/test_*.cpp)
if(NOT MONO_MSCKF_BUILD_TESTS)
  set(ADAPTER_TESTS "")
endif()
foreach(test_src ${ADAPTER_TESTS})
  get_filename_component(test_name ${test_src} NAME_WE)
  add_executable(${test_name} ${test_src})
  target_link_libraries(${test_name} mono_msckf_ros_common mono_msckf_test_support mono_msckf_gtest_main
    GTest::GTest Threads::Threads)
  set_target_properties(${test_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${test_name} COMMAND ${test_name})
  set_tests_properties(${test_name} PROPERTIES SKIP_REGULAR_EXPRESSION "MONO_MSCKF_SKIPPED_NO_FAILURE")
endforeach()
