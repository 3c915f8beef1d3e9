soi_library(common_dataset
  SOURCES crc32c.cpp record.cpp metadata.cpp writer.cpp reader.cpp file_io.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS Boost::headers)
add_library(soi::dataset ALIAS soi_common_dataset)
