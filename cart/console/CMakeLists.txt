# console: the browser console's server (docs/console.md): the control API as protobuf JSON over
# WebSocket, the page from web/ built into the binary, token login with session cookies, the
# live preview as MJPEG; Boost.Beast on one io thread, TLS through OpenSSL.
include(${CMAKE_CURRENT_SOURCE_DIR}/SoiEmbedFiles.cmake)
soi_library(cart_console
  SOURCES console_server.cpp console_options.cpp json_codec.cpp assets.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::cart_api soi::config soi::proto soi::core
  PRIVATE_LIBS Boost::headers OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
soi_embed_files(soi_cart_console ${CMAKE_CURRENT_SOURCE_DIR}/web)
# GCC 12 reports -Wnull-dereference inside Asio's scheduler and (with SOI_SANITIZE)
# -Wmaybe-uninitialized inside Beast's HTTP parser once they are inlined here
# (boost/asio/detail/impl/scheduler.ipp, boost/beast/http/impl/basic_parser.hpp): Boost's code.
set_source_files_properties(console_server.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-null-dereference;-Wno-maybe-uninitialized")
# The same files, installed for reading and for serving them from elsewhere (a reverse proxy);
# the daemon itself serves its built-in copy.
install(DIRECTORY web/ DESTINATION share/soi/console COMPONENT cart)
