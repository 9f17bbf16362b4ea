add_library(common_net framed_channel.cc)
target_link_libraries(common_net PUBLIC common_framing Boost::boost Threads::Threads)
