# The operators' side: a Qt-free link library, the scripting CLI and the Qt/VTK console.
add_subdirectory(link)
add_subdirectory(cli)
if(ROVER_BUILD_GUI)
  add_subdirectory(gui)
endif()
