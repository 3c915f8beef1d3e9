# serve: a sea served over HTTP to many walkers (docs/serving.md): the HTTP range reader (libcurl)
# the prefetcher reads through, `soi sea publish`'s layout and the locations a walker opens, and
# Debian's nginx as the server (the repo's server block nginx/soi-sea.conf, built into the
# program so `soi sea serve` and the load test run exactly the file a deployment copies).
find_package(CURL REQUIRED)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/nginx/soi-sea.conf)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/nginx/soi-sea.conf SOI_NGINX_BLOCK)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/nginx_block.cpp.new
     "// Generated from host/serve/nginx/soi-sea.conf by host/serve/CMakeLists.txt.\n"
     "#include \"soi/host/serve/nginx.hpp\"\n"
     "namespace soi::serve {\n"
     "const std::string& NginxServerBlock() {\n"
     "  static const std::string kBlock = R\"soi_nginx_conf(${SOI_NGINX_BLOCK})soi_nginx_conf\";\n"
     "  return kBlock;\n"
     "}\n"
     "}  // namespace soi::serve\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/nginx_block.cpp.new
               ${CMAKE_CURRENT_BINARY_DIR}/nginx_block.cpp COPYONLY)
soi_library(host_serve
  SOURCES http_source.cpp publish.cpp nginx.cpp ${CMAKE_CURRENT_BINARY_DIR}/nginx_block.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::sea soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS soi::digest CURL::libcurl Threads::Threads)
add_library(soi::serve ALIAS soi_host_serve)
install(FILES nginx/soi-sea.conf DESTINATION share/soi/nginx COMPONENT host)
