# api: the daemon's control API (proto/soi/v1/cart.proto) on a Unix SOCK_SEQPACKET socket: the
# server the daemon runs and the client that `soi cart` and the hil tests use.
soi_library(cart_api
  SOURCES api_session.cpp api_server.cpp api_client.cpp
  INCLUDE ${SOI_CART_INCLUDE}
  PUBLIC_LIBS soi::proto soi::core Threads::Threads)
