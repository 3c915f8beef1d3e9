# batch: host jobs as independent work units on an engine (docs/batch.md): the plan (stages of
# `soi` command lines with their outputs), each task's own record with its outputs' checksums
# (resume skips what is done), and the engines: local threads or Slurm job arrays (sbatch,
# squeue, scancel as child processes: the cluster's own tools, no library of it).
soi_library(host_batch
  SOURCES plan.cpp engine.cpp process.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS soi::dataset soi::digest Threads::Threads)
add_library(soi::batch ALIAS soi_host_batch)
set_source_files_properties(plan.cpp engine.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
