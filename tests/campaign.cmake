# The fault campaign (tests/campaign): every simulator fault in every phase of the cart's work,
# soi-cartd against soi-sim as processes. Label `campaign` (all cells, scripts/campaign); a
# three-cell sample is labelled hil so the test run covers the harness. campaign_table writes the
# table of docs/safety.md from the cells' JSON.
if(SOI_PART_SIM)
  soi_gtest(fault_campaign_tests LABEL campaign TIMEOUT 300 SERIAL
    SOURCES campaign/fault_campaign_test.cpp
    LIBS soi::cart_api soi::sim_client soi::dataset nlohmann_json::nlohmann_json)
  target_include_directories(fault_campaign_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hil)
  # libfaketime (Debian's faketime) steps soi-cartd's wall clock in the clock_jump cells; without
  # it those cells are skipped and say so.
  find_file(SOI_LIBFAKETIME libfaketimeMT.so.1
    PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/faketime /usr/lib/faketime NO_DEFAULT_PATH)
  target_compile_definitions(fault_campaign_tests PRIVATE
    SOI_LIBFAKETIME="$<$<BOOL:${SOI_LIBFAKETIME}>:${SOI_LIBFAKETIME}>"
    SOI_SIM_EXE="$<TARGET_FILE:soi-sim>" SOI_CARTD_EXE="$<TARGET_FILE:soi-cartd>"
    SOI_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
    SOI_CAMPAIGN_DEFAULT_OUT="${CMAKE_BINARY_DIR}/artifacts/campaign")
  add_dependencies(fault_campaign_tests soi-sim soi-cartd)
  add_test(NAME fault_campaign_sample
    COMMAND fault_campaign_tests
      --gtest_filter=Cells/FaultCampaign.ReactionIsThePromisedOne/zigzag__drive_crc:Cells/FaultCampaign.ReactionIsThePromisedOne/teleop__bumper:Cells/FaultCampaign.ReactionIsThePromisedOne/stop__power_loss)
  set_tests_properties(fault_campaign_sample PROPERTIES LABELS hil TIMEOUT 300 RUN_SERIAL TRUE
    ENVIRONMENT "SOI_CAMPAIGN_OUT=${CMAKE_BINARY_DIR}/artifacts/campaign-sample")

  add_executable(campaign_table campaign/campaign_table.cpp)
  target_link_libraries(campaign_table PRIVATE nlohmann_json::nlohmann_json)
  soi_project_target(campaign_table)
endif()
