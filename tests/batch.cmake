# soi batch (host/batch, docs/batch.md): plans, task records and the local engine with shell
# tasks; and the whole of it on a real one-node Slurm (label cluster; skipped where slurm-wlm or
# munge are missing): results identical to one process, a retry, a failure reported by id, a
# resume.
soi_gtest(batch_unit_tests LABEL unit TIMEOUT 120
  SOURCES unit/host/batch_test.cpp
  LIBS soi::batch soi::digest)
if(TARGET soi AND TARGET soi-sim-capture)
  add_test(NAME cluster_slurm_batch
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/slurm_batch_test.sh $<TARGET_FILE:soi>
      $<TARGET_FILE:soi-sim-capture> ${CMAKE_BINARY_DIR}/artifacts/cluster)
  set_tests_properties(cluster_slurm_batch PROPERTIES LABELS cluster TIMEOUT 300
    SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
soi_fuzzer(batch_plan_fuzzer
  SOURCES fuzz/batch_plan_fuzzer.cpp
  LIBS soi::batch
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/batch_plan_fuzzer)
