# libFuzzer harnesses (docs/RELIABILITY.md): configured by -DHALFJOINT_FUZZ=ON with clang,
# built and run by scripts/fuzz.sh. Seed corpora live in corpus/<harness>/.
foreach(harness state_restore skeleton_step option_parsers)
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_link_libraries(fuzz_${harness} PRIVATE halfjoint_core)
  # test_support.hpp (make_arm) is header-only and shared with the native tests.
  target_include_directories(fuzz_${harness} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                     ${PROJECT_SOURCE_DIR}/tests/native)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
endforeach()
