find_package(GTest REQUIRED)
# KDL is the independent oracle for the static torques (MODEL.md section 2).
find_package(orocos_kdl CONFIG REQUIRED)

file(GLOB HALFJOINT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(halfjoint_tests ${HALFJOINT_TEST_SOURCES})
target_link_libraries(halfjoint_tests PRIVATE halfjoint_core GTest::gtest GTest::gtest_main
                                              ${orocos_kdl_LIBRARIES})
target_include_directories(halfjoint_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_include_directories(halfjoint_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
include(GoogleTest)
gtest_discover_tests(halfjoint_tests DISCOVERY_TIMEOUT 60)
