# The image component of common: Image, JPEG (TurboJPEG), PNG (libpng), PSNR/SSIM.
soi_gtest(image_unit_tests LABEL unit
  SOURCES unit/common/image_image_test.cpp unit/common/image_jpeg_test.cpp unit/common/image_png_test.cpp
          unit/common/image_metrics_test.cpp
  LIBS soi::image)
# The unit tests check that every fuzz seed file is valid input.
target_compile_definitions(image_unit_tests PRIVATE
  SOI_IMAGE_CORPUS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus")
soi_gtest(image_stability_tests LABEL stability
  SOURCES stability/image_metrics_stability_test.cpp
  LIBS soi::image)
soi_benchmark(image_bench
  SOURCES bench/image_bench.cpp
  LIBS soi::image PkgConfig::TURBOJPEG)
soi_fuzzer(image_jpeg_fuzzer
  SOURCES fuzz/image_jpeg_fuzzer.cpp
  LIBS soi::image
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/image_jpeg_fuzzer)
soi_fuzzer(image_png_fuzzer
  SOURCES fuzz/image_png_fuzzer.cpp
  LIBS soi::image
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/image_png_fuzzer)
