# The cart console's server (cart/console): HTTP, login, WebSocket JSON API, preview, TLS, with
# a fake ApiHandler and Beast clients in the test process; the JSON decoder's fuzzer.
soi_gtest(cart_console_unit_tests LABEL unit
  SOURCES unit/cart/cart_console_server_test.cpp unit/cart/cart_console_codec_test.cpp
  LIBS soi::cart_console Boost::headers OpenSSL::SSL OpenSSL::Crypto)
soi_fuzzer(cart_console_request_fuzzer
  SOURCES fuzz/cart_console_request_fuzzer.cpp
  LIBS soi::cart_console
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/cart_console_request_fuzzer)
# GCC 12 reports -Wnull-dereference inside Asio's scheduler and (with SOI_SANITIZE)
# -Wmaybe-uninitialized inside Beast's HTTP parser once they are inlined here
# (boost/asio/detail/impl/scheduler.ipp, boost/beast/http/impl/basic_parser.hpp): Boost's code.
set_source_files_properties(unit/cart/cart_console_server_test.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-null-dereference;-Wno-maybe-uninitialized")
