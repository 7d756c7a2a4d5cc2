# libFuzzer targets, one per reader (SPHERECAL_FUZZ=ON, clang only; scripts/fuzz builds and
# runs them). The whole build is instrumented with ASan + UBSan and fuzzer coverage
# (top-level CMakeLists.txt); each target links libFuzzer's main.
set(SPHERECAL_FUZZ_TARGETS pcd manifest poses result import)
foreach(t IN LISTS SPHERECAL_FUZZ_TARGETS)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE spherecal_io spherecal_cell_io)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()

# Each target as a bounded ctest run (label fuzz): seeds from fuzz/corpus/<target>, new
# inputs kept in the build tree, format keywords from fuzz/dict/<target>.dict. A crash, a
# broken error contract (abort), an input slower than 10 s or one needing more than 2 GB
# fails the test and leaves the input as build-fuzz/fuzz-artifacts/<target>-crash-*.
foreach(t IN LISTS SPHERECAL_FUZZ_TARGETS)
  set(_corpus ${CMAKE_BINARY_DIR}/fuzz-corpus/${t})
  set(_artifacts ${CMAKE_BINARY_DIR}/fuzz-artifacts)
  file(MAKE_DIRECTORY ${_corpus} ${_artifacts})
  add_test(NAME fuzz_${t}
    COMMAND fuzz_${t} -max_total_time=${SPHERECAL_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
      -dict=${CMAKE_CURRENT_SOURCE_DIR}/dict/${t}.dict -artifact_prefix=${_artifacts}/${t}-
      -print_final_stats=1 ${_corpus} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  # COST: the fuzz runs start before the short suites scripts/test runs beside them, which
  # then fill the core a fifth run leaves idle.
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 600 COST ${SPHERECAL_FUZZ_SECONDS}
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1")
endforeach()
