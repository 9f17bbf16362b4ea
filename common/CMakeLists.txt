# Code both sides need. One folder, one library, one job.
add_subdirectory(status)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(framing)
add_subdirectory(net)
add_subdirectory(options)
add_subdirectory(kinematics)
