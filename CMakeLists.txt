cmake_minimum_required(VERSION 3.25)
project(handrig VERSION 0.1 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_program(CCACHE ccache)
if(CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE})
endif()

find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(embree 3 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EXIV2 REQUIRED IMPORTED_TARGET exiv2)
pkg_check_modules(LIBHEIF REQUIRED IMPORTED_TARGET libheif)

# Our targets build with -Wall -Wextra -Werror. GCC 12 reports false -Wrestrict warnings inside
# libstdc++'s std::string (GCC bug 105329), so that one warning is off.
set(HANDRIG_WARNINGS -Wall -Wextra -Werror -Wno-restrict)

enable_testing()
include(GoogleTest)

# A module is src/<name>/*.cpp with public headers in include/handrig/<name>/; its tests are
# tests/<name>/*_test.cpp, built into one gtest binary registered as one ctest target.
function(handrig_module name)
  cmake_parse_arguments(M "" "" "PUBLIC;PRIVATE" ${ARGN})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_library(handrig_${name} STATIC ${srcs})
  target_include_directories(handrig_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(handrig_${name} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
  target_compile_options(handrig_${name} PRIVATE ${HANDRIG_WARNINGS})
  file(GLOB tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${name}/*_test.cpp)
  if(tests)
    add_executable(test_${name} ${tests})
    target_link_libraries(test_${name} PRIVATE handrig_${name} GTest::gtest GTest::gtest_main)
    target_compile_options(test_${name} PRIVATE ${HANDRIG_WARNINGS})
    target_compile_definitions(test_${name} PRIVATE
      HANDRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HANDRIG_BINARY_DIR="${PROJECT_BINARY_DIR}")
    add_test(NAME ${name} COMMAND test_${name} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
endfunction()

handrig_module(core PUBLIC spdlog::spdlog nlohmann_json::nlohmann_json yaml-cpp Threads::Threads)
handrig_module(io PUBLIC handrig_core Eigen3::Eigen ${OpenCV_LIBS}
                  PRIVATE PkgConfig::EXIV2 PkgConfig::LIBHEIF)
handrig_module(geometry PUBLIC handrig_io PRIVATE embree)
handrig_module(ingest PUBLIC handrig_io)
handrig_module(colmap PUBLIC handrig_io PRIVATE SQLite::SQLite3)
handrig_module(synth PUBLIC handrig_geometry)
handrig_module(eval PUBLIC handrig_geometry PRIVATE handrig_synth)  # synth: tests only

# The driver: every implemented module linked into one executable.
file(GLOB pipeline_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/pipeline/*.cpp)
list(FILTER pipeline_srcs EXCLUDE REGEX ".*/main\\.cpp$")
add_library(handrig_pipeline STATIC ${pipeline_srcs})
target_include_directories(handrig_pipeline PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR})
foreach(m core io geometry ingest colmap synth eval)
  if(TARGET handrig_${m})
    target_link_libraries(handrig_pipeline PUBLIC handrig_${m})
  endif()
endforeach()
target_link_libraries(handrig_pipeline PUBLIC CLI11::CLI11)
target_compile_options(handrig_pipeline PRIVATE ${HANDRIG_WARNINGS})
add_executable(handrig pipeline/main.cpp)
target_link_libraries(handrig PRIVATE handrig_pipeline)
target_compile_options(handrig PRIVATE ${HANDRIG_WARNINGS})

file(GLOB pipeline_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/pipeline/*_test.cpp)
if(pipeline_tests)
  add_executable(test_pipeline ${pipeline_tests})
  target_link_libraries(test_pipeline PRIVATE handrig_pipeline GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_pipeline PRIVATE
    HANDRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HANDRIG_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME pipeline COMMAND test_pipeline WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
endif()

# End-to-end tests run the real binary on real data (tests/e2e/*.sh).
file(GLOB e2e_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/e2e/*_test.sh)
foreach(t ${e2e_tests})
  get_filename_component(n ${t} NAME_WE)
  add_test(NAME e2e_${n} COMMAND bash ${t} $<TARGET_FILE:handrig> ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e_${n} PROPERTIES TIMEOUT 1800 LABELS e2e)
endforeach()
