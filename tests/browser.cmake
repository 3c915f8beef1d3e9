# The operator console (cart/console/web) in headless Chromium, driven by playwright-core, against
# soi-cartd and soi-sim (tests/browser/README.md). Needs node, tests/browser/node_modules and
# Chromium (scripts/setup); without them the test fails and says so.
if(TARGET soi-sim AND TARGET soi-cartd)
  set(SOI_CHROMIUM /usr/bin/chromium CACHE FILEPATH "Chromium for the browser tests")
  set(browser_artifacts ${CMAKE_CURRENT_BINARY_DIR}/browser-artifacts)
  add_test(NAME browser_console
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh
            --chromium ${SOI_CHROMIUM}
            --sim $<TARGET_FILE:soi-sim> --cartd $<TARGET_FILE:soi-cartd>
            --scenes ${CMAKE_SOURCE_DIR}/scenes --artifacts ${browser_artifacts})
  set_tests_properties(browser_console PROPERTIES LABELS browser RUN_SERIAL TRUE TIMEOUT 600)
endif()

# The demo's report: `soi demo --quick` end to end (soi-sim, soi-cartd over Modbus RTU, every host
# stage), then report.html in headless Chromium with its images (tests/browser/README.md).
if(TARGET soi AND TARGET soi-sim AND TARGET soi-cartd)
  add_test(NAME browser_demo_report
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh report_test.mjs
            --chromium ${SOI_CHROMIUM} --soi $<TARGET_FILE:soi>
            --artifacts ${CMAKE_CURRENT_BINARY_DIR}/browser-artifacts/report)
  set_tests_properties(browser_demo_report PROPERTIES LABELS browser RUN_SERIAL TRUE TIMEOUT 900)
endif()
