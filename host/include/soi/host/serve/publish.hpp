// A sea laid out for a static web server, and the way a walker opens one (docs/serving.md).
//
// `soi sea publish SEA.soi DIR` writes
//   DIR/sea.soi     the container as it is: its directory already gives every node's byte range,
//                   so a walker needs no other index (a hard link when DIR is on the same file
//                   system, else a copy)
//   DIR/scene.yaml  the scene it was captured in (walkable region, proxy), when one is known
//   DIR/sea.json    the manifest, written last: what a viewer needs before its first range
//                   request (the container's name, size and SHA-256, the directory's byte range,
//                   image size, counts, the capture's bounds and the scene's name)
// Each file appears under its name complete (written aside, then renamed), the manifest last, so
// a reader that finds sea.json finds the whole publication.
//
// OpenSeaLocation takes what a user types after `soi walk` or `soi render --sea`: a container
// file, a published directory, or a URL of either (http://host/path/sea or .../sea/sea.soi).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"
#include "soi/host/sea/byte_source.hpp"
#include "soi/host/serve/http_source.hpp"

namespace soi::serve {

inline constexpr const char* kManifestName = "sea.json";
inline constexpr const char* kContainerName = "sea.soi";
inline constexpr const char* kSceneName = "scene.yaml";
inline constexpr const char* kManifestFormat = "soi-sea-publication";
inline constexpr int kManifestVersion = 1;

struct PublishOptions {
  // The scene to publish beside the container; empty: the container's metadata source.scene_file
  // when that file exists (absolute, as written, or beside the container), else none.
  std::filesystem::path scene;
  bool copy = false;         // always copy the container (never a hard link)
  bool verify_blobs = true;  // check every blob's CRC32C before publishing
};

struct PublishSummary {
  std::filesystem::path container, manifest, scene;  // scene empty when none was published
  std::uint64_t bytes = 0;
  std::string sha256;
  std::size_t nodes = 0, images = 0;
  bool linked = false;  // hard-linked rather than copied
};

// Errors name the container (its validation), the scene, or the file that could not be written.
Result<PublishSummary> Publish(const std::filesystem::path& container,
                               const std::filesystem::path& dir,
                               const PublishOptions& options = {});

// Parses a manifest (sea.json) and checks its fields (format, version, container name without a
// path, size, scene); errors name `source` and the field that is wrong.
Result<nlohmann::json> ParseManifest(std::string_view text, const std::string& source);

struct SeaLocation {
  std::shared_ptr<sea::ByteSource> source;
  bool remote = false;
  std::string container;    // the container's path or URL
  nlohmann::json manifest;  // the publication's sea.json; null for a bare container
  // The published scene as a local file (fetched into a cache directory for a URL); empty when
  // the publication has none or this is a bare container.
  std::filesystem::path scene;
};

// True when `input` names a sea: a URL, a regular file, or a directory holding sea.json.
bool IsSeaLocation(const std::string& input);

// Opens what IsSeaLocation accepts. A URL not ending in .soi is a publication: its sea.json is
// read first and its container's size checked against the manifest's. Errors name the location
// and what was found there.
Result<SeaLocation> OpenSeaLocation(const std::string& location, const HttpOptions& http = {});

}  // namespace soi::serve
