# Fuzz harnesses (one LLVMFuzzerTestOneInput a file) and their seed corpora in corpus/<name>/.
# With ROVER_BUILD_FUZZERS (clang; deploy/fuzz.sh) each becomes a libFuzzer binary <name>_fuzzer;
# otherwise each becomes <name>_replay, and ctest's fuzz_replay.<name> runs the checked-in corpus
# through it, so an input that once crashed is tried on every build.
add_library(rover_fuzz_support STATIC fuzz_input_file.cc)

# rover_add_fuzzer(NAME name SOURCES a.cc ... LIBS lib ...)
function(rover_add_fuzzer)
  cmake_parse_arguments(F "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(ROVER_BUILD_FUZZERS)
    set(target ${F_NAME}_fuzzer)
    add_executable(${target} ${F_SOURCES})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  else()
    set(target ${F_NAME}_replay)
    add_executable(${target} ${F_SOURCES} replay_main.cc)
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    add_test(NAME fuzz_replay.${F_NAME} COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${F_NAME})
    set_tests_properties(fuzz_replay.${F_NAME} PROPERTIES LABELS fuzz TIMEOUT 120
                         ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")
  endif()
  target_link_libraries(${target} PRIVATE rover_fuzz_support ${F_LIBS})
endfunction()

rover_add_fuzzer(NAME frame_decoder SOURCES frame_decoder_fuzzer.cc LIBS common_framing)
# The session and the server's option checks are compiled in alone, not with rover_server_core:
# that library brings the whole autonomy, which a harness of the byte handling does not run.
rover_add_fuzzer(NAME session
  SOURCES session_fuzzer.cc ${CMAKE_SOURCE_DIR}/rover_server/server/session.cc
  LIBS common_net common_framing common_options rover_proto spdlog::spdlog)
rover_add_fuzzer(NAME options
  SOURCES options_fuzzer.cc ${CMAKE_SOURCE_DIR}/rover_server/server/server_options.cc
          ${CMAKE_SOURCE_DIR}/rover_server/behaviors/drive_options.cc
  LIBS rover_sim rover_estimation common_options)
rover_add_fuzzer(NAME world SOURCES world_fuzzer.cc LIBS rover_sim)
# The reader alone, not rover_lab's localization library it ships in.
rover_add_fuzzer(NAME ply_reader SOURCES ply_reader_fuzzer.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/ply_reader.cc
  LIBS common_status Eigen3::Eigen)
rover_add_fuzzer(NAME calibration_yaml SOURCES calibration_yaml_fuzzer.cc LIBS common_camera)
