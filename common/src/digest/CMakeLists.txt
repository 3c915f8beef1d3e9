# digest: SHA-256 of files and bytes (OpenSSL's EVP): a publication's content hash, a batch
# task's output checksums.
soi_library(common_digest
  SOURCES sha256.cpp
  INCLUDE ${SOI_COMMON_INCLUDE}
  PUBLIC_LIBS soi::core
  PRIVATE_LIBS OpenSSL::Crypto)
add_library(soi::digest ALIAS soi_common_digest)
