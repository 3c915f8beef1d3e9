# prefetch: the cut through the multiresolution tree kept in memory by an asynchronous
# prefetching thread (vis2002 section 6), reads paced by a bandwidth-limited reader, and the
# triangle of cached images around a viewpoint; the cut as the renderer's image source over a
# sea container (prefetch_source). The cut works on a projection of the tree and a decode
# callback; the adapter links render and sea (neither links prefetch).
soi_library(host_prefetch
  SOURCES prefetcher.cpp prefetch_source.cpp
  INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../include
  PUBLIC_LIBS soi::render soi::sea soi::navspace soi::geometry soi::core Threads::Threads)
add_library(soi::prefetch ALIAS soi_host_prefetch)
