# Qt-free client library: connect, command, await acks, subscribe. Used by cli/ and gui/.
add_library(ground_link rover_link.cc)
target_link_libraries(ground_link PUBLIC rover_proto common_status common_net
                      PRIVATE common_framing Boost::boost Threads::Threads)
