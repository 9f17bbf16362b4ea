# Asio server: listener, one session per client on its own strand, authority, dispatch, heartbeat.
# The archive is reached through envelope_recorder.h and behaviors/persistent_state.h only.
add_library(rover_server_core rover_server.cc session.cc authority.cc server_options.cc)
target_link_libraries(rover_server_core PUBLIC common_net common_framing rover_behaviors
                      rover_hardware rover_proto spdlog::spdlog)
