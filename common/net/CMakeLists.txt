find_package(OpenSSL 3 REQUIRED)
add_library(common_net framed_channel.cc bulk_write_gate.cc tls.cc dev_pki.cc)
target_link_libraries(common_net PUBLIC common_framing common_status common_options Boost::boost OpenSSL::SSL
                      OpenSSL::Crypto Threads::Threads)
