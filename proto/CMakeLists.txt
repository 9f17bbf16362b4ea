# Wire messages and option messages, compiled once into one library both sides link.
# protoc runs with the repository root as its only import path, so imports read
# "proto/x.proto" and generated headers are included as "proto/x.pb.h" from the build tree.
set(ROVER_PROTO_NAMES navigation autonomy safety session manipulation segmentation commands telemetry imagery envelope options world perception
    sim_physics sim_sensors calibration estimation archive planning security)
set(ROVER_PROTO_SOURCES)
foreach(name ${ROVER_PROTO_NAMES})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.proto)
  set(out_cc ${CMAKE_BINARY_DIR}/proto/${name}.pb.cc)
  set(out_h ${CMAKE_BINARY_DIR}/proto/${name}.pb.h)
  add_custom_command(
    OUTPUT ${out_cc} ${out_h}
    COMMAND protobuf::protoc --cpp_out=${CMAKE_BINARY_DIR} -I ${CMAKE_SOURCE_DIR} ${src}
    DEPENDS ${src} protobuf::protoc
    COMMENT "protoc ${name}.proto"
    VERBATIM)
  list(APPEND ROVER_PROTO_SOURCES ${out_cc})
endforeach()
add_library(rover_proto STATIC ${ROVER_PROTO_SOURCES})
target_include_directories(rover_proto PUBLIC ${CMAKE_BINARY_DIR})
target_link_libraries(rover_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to keep warning-clean.
target_compile_options(rover_proto PRIVATE -w)
