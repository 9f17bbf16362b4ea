add_library(common_geometry INTERFACE)
target_include_directories(common_geometry INTERFACE ${CMAKE_SOURCE_DIR})
target_link_libraries(common_geometry INTERFACE Eigen3::Eigen)
