add_library(common_status INTERFACE)
target_include_directories(common_status INTERFACE ${CMAKE_SOURCE_DIR})
