# navspace: Delaunay navigation spaces (plane, sphere, spacetime).
# The exact-predicate checkers use CGAL directly, independently of the library; they are built
# once and shared by the unit and stability suites.
add_library(navspace_test_checks STATIC support/navspace_exact_checks.cpp)
target_link_libraries(navspace_test_checks PUBLIC soi::navspace PRIVATE CGAL::CGAL)
target_include_directories(navspace_test_checks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/unit)
soi_project_target(navspace_test_checks)
set_source_files_properties(support/navspace_exact_checks.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

soi_gtest(navspace_unit_tests LABEL unit
  SOURCES unit/common/navspace_test.cpp
  LIBS soi::navspace navspace_test_checks)
soi_gtest(navspace_stability_tests LABEL stability
  SOURCES stability/navspace_stability_test.cpp
  LIBS soi::navspace navspace_test_checks)
soi_benchmark(navspace_bench
  SOURCES bench/navspace_bench.cpp
  LIBS soi::navspace)
