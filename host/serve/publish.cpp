#include "soi/host/serve/publish.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "soi/common/core/atomic_file.hpp"
#include "soi/common/digest/sha256.hpp"
#include "soi/host/sea/container.hpp"

namespace soi::serve {

namespace fs = std::filesystem;

namespace {

// The container into DIR: a hard link when allowed and possible, else a copy; both aside first.
Result<bool> PlaceContainer(const fs::path& from, const fs::path& to, bool copy) {
  const fs::path tmp = to.string() + ".partial";
  std::error_code ec;
  fs::remove(tmp, ec);
  bool linked = false;
  if (!copy) {
    fs::create_hard_link(from, tmp, ec);
    linked = !ec;
  }
  if (!linked) {
    fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
    if (ec)
      return IoError("copying " + from.string() + " to " + tmp.string() + ": " + ec.message());
  }
  // A web server's ETag is typically the mtime in seconds and the size (nginx's is): a new
  // container of the old one's size published within the same second would look unchanged to
  // a walker holding the old ETag, so its mtime moves past the old one's.
  if (fs::exists(to, ec) && fs::file_size(to, ec) == fs::file_size(tmp, ec)) {
    const auto old_time = fs::last_write_time(to, ec);
    if (!ec && fs::last_write_time(tmp, ec) < old_time + std::chrono::seconds(1))
      fs::last_write_time(tmp, old_time + std::chrono::seconds(1), ec);
  }
  fs::rename(tmp, to, ec);
  if (ec) return IoError("renaming " + tmp.string() + " to " + to.string() + ": " + ec.message());
  return linked;
}

std::string NowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Where fetched publication files are kept: $XDG_CACHE_HOME/soi/seas, ~/.cache/soi/seas, or the
// temporary directory.
fs::path CacheDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != 0)
    return fs::path(x) / "soi" / "seas";
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != 0)
    return fs::path(h) / ".cache" / "soi" / "seas";
  return fs::temp_directory_path() / "soi-seas";
}

std::string Trim(std::string url) {
  while (!url.empty() && url.back() == '/') url.pop_back();
  return url;
}

}  // namespace

namespace {
Status CheckManifest(const nlohmann::json& m, const std::string& source) {
  if (!m.is_object()) return Corrupt(source + ": expected a JSON object");
  if (!m.contains("format") || m["format"] != kManifestFormat)
    return Corrupt(source + ": format: expected \"" + std::string(kManifestFormat) + "\"");
  if (!m.contains("version") || !m["version"].is_number_integer() ||
      m["version"].get<int>() != kManifestVersion)
    return Unsupported(source + ": version: expected " + std::to_string(kManifestVersion));
  if (!m.contains("container") || !m["container"].is_string())
    return Corrupt(source + ": container: expected the container's file name");
  const std::string c = m["container"].get<std::string>();
  if (c.empty() || c.find('/') != std::string::npos || c == "." || c == "..")
    return Corrupt(source + ": container: '" + c + "' is not a plain file name");
  if (!m.contains("size") || !m["size"].is_number_unsigned())
    return Corrupt(source + ": size: expected the container's size in bytes");
  if (m.contains("scene") && !m["scene"].is_null()) {
    if (!m["scene"].is_string() || m["scene"].get<std::string>().find('/') != std::string::npos)
      return Corrupt(source + ": scene: expected a plain file name or null");
  }
  return Status::Ok();
}
}  // namespace

Result<nlohmann::json> ParseManifest(std::string_view text, const std::string& source) {
  nlohmann::json m = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (m.is_discarded()) return Corrupt(source + ": not JSON");
  SOI_RETURN_IF_ERROR(CheckManifest(m, source));
  return m;
}

Result<PublishSummary> Publish(const fs::path& container, const fs::path& dir,
                               const PublishOptions& options) {
  SOI_ASSIGN_OR_RETURN(std::unique_ptr<sea::SeaFile> file, sea::SeaFile::Open(container));
  const sea::SeaDirectory& d = file->directory();
  if (options.verify_blobs) {
    for (std::size_t b = 0; b < d.blobs().size(); ++b) {
      auto bytes = file->ReadBlob(static_cast<std::int32_t>(b));
      if (!bytes.ok()) return bytes.status().WithContext("publishing " + container.string());
    }
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("creating " + dir.string() + ": " + ec.message());

  // The container's own scene when the metadata names one that exists here.
  fs::path scene = options.scene;
  if (scene.empty()) {
    auto named = sea::SceneFile(d, container);
    if (named.ok() && fs::is_regular_file(*named, ec)) scene = *named;
  }
  if (!options.scene.empty() && !fs::is_regular_file(options.scene, ec))
    return NotFound("scene " + options.scene.string() + ": no such file");

  PublishSummary sum;
  sum.container = dir / kContainerName;
  sum.manifest = dir / kManifestName;
  sum.nodes = d.nodes().size();
  sum.images = d.image_count();
  // The manifest goes first out of the way: a reader never sees a new container with an old
  // manifest that claims another size.
  fs::remove(sum.manifest, ec);
  SOI_ASSIGN_OR_RETURN(sum.linked, PlaceContainer(container, sum.container, options.copy));
  sum.bytes = fs::file_size(sum.container, ec);
  SOI_ASSIGN_OR_RETURN(sum.sha256, Sha256File(sum.container));
  if (!scene.empty()) {
    SOI_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(scene));
    sum.scene = dir / kSceneName;
    SOI_RETURN_IF_ERROR(WriteFileAtomically(sum.scene, text));
  } else {
    fs::remove(dir / kSceneName, ec);
  }

  const sea::SeaHeader& h = d.header();
  double bounds[4] = {
      std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
      -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const sea::SeaNode& n : d.nodes()) {
    bounds[0] = std::min(bounds[0], n.tree.position.x());
    bounds[1] = std::min(bounds[1], n.tree.position.y());
    bounds[2] = std::max(bounds[2], n.tree.position.x());
    bounds[3] = std::max(bounds[3], n.tree.position.y());
  }
  nlohmann::json m;
  m["format"] = kManifestFormat;
  m["version"] = kManifestVersion;
  m["container"] = kContainerName;
  m["size"] = sum.bytes;
  m["sha256"] = sum.sha256;
  m["published"] = NowUtc();
  // What a viewer reads first: the header, then the directory (node table, blob index, metadata).
  m["header_bytes"] = sea::kSeaHeaderSize;
  m["directory_range"] = {h.table_offset, h.file_size() - 1};
  m["image"] = {{"width", h.width}, {"height", h.height}, {"codec", sea::CodecName(h.codec)}};
  m["nodes"] = sum.nodes;
  m["blobs"] = d.blobs().size();
  m["images"] = sum.images;
  m["root"] = h.root;
  m["bounds_m"] = {bounds[0], bounds[1], bounds[2], bounds[3]};
  m["scene"] = sum.scene.empty() ? nlohmann::json() : nlohmann::json(kSceneName);
  if (d.metadata().is_object() && d.metadata().contains("source") &&
      d.metadata()["source"].is_object() && d.metadata()["source"].contains("scene"))
    m["scene_name"] = d.metadata()["source"]["scene"];
  SOI_RETURN_IF_ERROR(WriteFileAtomically(sum.manifest, m.dump(2) + "\n"));
  return sum;
}

bool IsSeaLocation(const std::string& input) {
  if (IsUrl(input)) return true;
  std::error_code ec;
  if (fs::is_regular_file(input, ec)) return true;
  return fs::is_directory(input, ec) && fs::is_regular_file(fs::path(input) / kManifestName, ec);
}

Result<SeaLocation> OpenSeaLocation(const std::string& location, const HttpOptions& http) {
  SeaLocation out;
  std::string manifest_text, manifest_source;
  std::function<Result<std::string>(const std::string&)> fetch;  // a publication's small files
  std::string base;
  if (IsUrl(location)) {
    out.remote = true;
    const std::string url = Trim(location);
    if (url.size() > 4 && url.compare(url.size() - 4, 4, ".soi") == 0) {
      out.container = url;
    } else {
      base = url;
      fetch = [&http](const std::string& u) { return HttpGet(u, http); };
    }
  } else {
    std::error_code ec;
    if (fs::is_directory(location, ec)) {
      base = Trim(location);
      fetch = [](const std::string& p) { return ReadWholeFile(p); };
    } else {
      out.container = location;
    }
  }
  if (!base.empty()) {
    manifest_source = base + "/" + kManifestName;
    auto text = fetch(manifest_source);
    if (!text.ok()) {
      return Status(text.status().code(),
                    text.status().message() +
                        "; expected a published sea there (soi sea publish) or a .soi container");
    }
    SOI_ASSIGN_OR_RETURN(out.manifest, ParseManifest(*text, manifest_source));
    out.container = base + "/" + out.manifest["container"].get<std::string>();
    if (out.manifest.contains("scene") && out.manifest["scene"].is_string()) {
      const std::string scene_name = out.manifest["scene"].get<std::string>();
      if (!out.remote) {
        out.scene = fs::path(base) / scene_name;
      } else {
        SOI_ASSIGN_OR_RETURN(std::string scene_text, fetch(base + "/" + scene_name));
        const std::string key = out.manifest.value("sha256", std::string("unversioned"));
        const fs::path cache = CacheDir() / key.substr(0, 16);
        std::error_code ec;
        fs::create_directories(cache, ec);
        if (ec) return IoError("creating " + cache.string() + ": " + ec.message());
        out.scene = cache / scene_name;
        SOI_RETURN_IF_ERROR(WriteFileAtomically(out.scene, scene_text));
      }
    }
  }
  if (out.remote) {
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<HttpSource> s, HttpSource::Open(out.container, http));
    out.source = std::move(s);
  } else {
    SOI_ASSIGN_OR_RETURN(std::unique_ptr<sea::ByteSource> s, sea::OpenFileSource(out.container));
    out.source = std::move(s);
  }
  if (!out.manifest.is_null()) {
    const auto want = out.manifest["size"].get<std::uint64_t>();
    if (out.source->size() != want) {
      return Corrupt(out.container + ": " + std::to_string(out.source->size()) +
                     " bytes, the manifest " + manifest_source + " says " + std::to_string(want) +
                     " (a publication half replaced? publish it again)");
    }
  }
  return out;
}

}  // namespace soi::serve
