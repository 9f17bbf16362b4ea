# The operators' console: Qt 5 widgets and a VTK 3D view, on the Qt-free link library.
set(CMAKE_AUTOMOC ON)
add_library(ground_gui STATIC
  link_bridge.cc connection_bar.cc map_view.cc stereo_view.cc terrain_view.cc routines_panel.cc
  event_log.cc sky_view.cc micro_camera_view.cc image_convert.cc estimation_readout.cc error_plot.cc
  main_window.cc replay_bar.cc segmentation_overlay.cc sample_book.cc cache_panel.cc sample_list.cc
  samples_panel.cc nav_field.cc nav_panel.cc executive_panel.cc executive_stage_strip.cc executive_step_log.cc
  trench_panel.cc)
target_link_libraries(ground_gui PUBLIC ground_link ground_cli_steps rover_archive rover_planning Qt5::Widgets Qt5::Charts common_geometry
                      VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore VTK::InteractionStyle
                      VTK::FiltersSources VTK::FiltersCore VTK::RenderingAnnotation VTK::RenderingFreeType
                      VTK::CommonCore)
vtk_module_autoinit(TARGETS ground_gui MODULES VTK::GUISupportQt VTK::RenderingOpenGL2
                    VTK::InteractionStyle VTK::RenderingFreeType VTK::RenderingAnnotation)

add_executable(ground_station main.cc)
target_link_libraries(ground_station PRIVATE ground_gui CLI11::CLI11)
