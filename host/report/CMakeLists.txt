# report: the HTML/SVG writer of the host's reports (pages, escaping, histograms, line plots).
soi_library(host_report
  SOURCES html.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::core
  PRIVATE_LIBS fmt::fmt)
add_library(soi::report ALIAS soi_host_report)
