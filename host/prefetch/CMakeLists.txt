# prefetch: the cut through the multiresolution tree kept in memory by an asynchronous
# prefetching thread (vis2002 section 6), reads paced by a bandwidth-limited reader, and the
# triangle of cached images around a viewpoint. Works on a projection of the tree (positions,
# bounds, blob offsets) and a decode callback, so it depends on common only.
soi_library(host_prefetch
  SOURCES prefetcher.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::navspace soi::geometry soi::core Threads::Threads)
add_library(soi::prefetch ALIAS soi_host_prefetch)
