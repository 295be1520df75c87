find_package(benchmark REQUIRED)
file(GLOB HALFJOINT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(halfjoint_bench ${HALFJOINT_BENCH_SOURCES})
target_link_libraries(halfjoint_bench PRIVATE halfjoint_core benchmark::benchmark
                                              benchmark::benchmark_main)
target_include_directories(halfjoint_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Fixed work per run for instruction counts and exact comparisons (count_frames.cpp).
add_executable(halfjoint_count count_frames.cpp)
target_link_libraries(halfjoint_count PRIVATE halfjoint_core)
