add_library(common_options options_loader.cc)
target_link_libraries(common_options PUBLIC common_status protobuf::libprotobuf)
target_compile_definitions(common_options PRIVATE
  ROVER_SOURCE_DEPLOY_DIR="${ROVER_SOURCE_DEPLOY_DIR}")
