// The features file (features_file.hpp): explicit little-endian fields, every read bounds-checked
// and its failure named by byte offset.
#include "soi/host/features/features_file.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <unordered_set>

#include "soi/common/dataset/crc32c.hpp"
#include "soi/host/report/html.hpp"

namespace soi::features {
namespace {

constexpr char kMagic[8] = {'S', 'O', 'I', 'F', 'E', 'A', 'T', '1'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 + 4 + 4;
constexpr std::size_t kObservationBytes = 8 + 4 + 4;
constexpr std::size_t kFeatureBytes = 3 * 8 + 4 + 4 + 8 + 4;

static_assert(std::endian::native == std::endian::little, "the file is little-endian");

template <typename T>
void Put(std::vector<std::uint8_t>& out, T v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> b) : b_(b) {}
  std::size_t at() const { return at_; }
  std::size_t left() const { return b_.size() - at_; }
  template <typename T>
  bool Get(T* v) {
    if (left() < sizeof(T)) return false;
    std::memcpy(v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t at_ = 0;
};

Status Bad(std::size_t at, const std::string& what) {
  return Corrupt("features: byte " + std::to_string(at) + ": " + what);
}

}  // namespace

std::vector<std::uint8_t> EncodeFeatures(const FeaturesFile& file) {
  std::vector<std::uint8_t> out;
  std::size_t n_obs = 0;
  for (const GlobalFeature& f : file.set.features) n_obs += f.observations.size();
  out.reserve(kHeaderBytes + file.images.size() * 16 + file.set.features.size() * kFeatureBytes +
              n_obs * kObservationBytes + 4);
  for (char c : kMagic) out.push_back(static_cast<std::uint8_t>(c));
  Put(out, kVersion);
  Put(out, static_cast<std::uint32_t>(file.set.features.size()));
  Put(out, static_cast<std::uint64_t>(n_obs));
  Put(out, static_cast<std::uint32_t>(file.images.size()));
  Put(out, std::uint32_t{0});
  for (const FeaturesFile::Image& im : file.images) {
    Put(out, static_cast<std::int64_t>(im.id));
    Put(out, im.frame_number);
  }
  for (const GlobalFeature& f : file.set.features) {
    for (int k = 0; k < 3; ++k) Put(out, f.point[k]);
    Put(out, f.residual_px);
    Put(out, f.tracks);
    Put(out, static_cast<std::int64_t>(f.source));
    Put(out, static_cast<std::uint32_t>(f.observations.size()));
    for (const Observation& o : f.observations) {
      Put(out, static_cast<std::int64_t>(o.image));
      Put(out, o.x);
      Put(out, o.y);
    }
  }
  Put(out, dataset::Crc32c(out.data(), out.size()));
  return out;
}

Result<FeaturesFile> DecodeFeatures(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kHeaderBytes + 4) {
    return Bad(0, "the file has " + std::to_string(bytes.size()) + " bytes, a header needs " +
                      std::to_string(kHeaderBytes + 4));
  }
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) {
    return Bad(0, "not a features file (expected the magic \"SOIFEAT1\")");
  }
  std::uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, bytes.data() + bytes.size() - 4, 4);
  if (dataset::Crc32c(bytes.data(), bytes.size() - 4) != stored_crc) {
    return Bad(bytes.size() - 4, "the CRC32C trailer does not match the contents");
  }
  Reader r(bytes.subspan(0, bytes.size() - 4));
  char magic[8];
  std::uint32_t version = 0, n_features = 0, n_images = 0, reserved = 0;
  std::uint64_t n_obs = 0;
  r.Get(&magic);
  r.Get(&version);
  if (version != kVersion) {
    return Bad(8, "version " + std::to_string(version) + ", this reader knows " +
                      std::to_string(kVersion));
  }
  r.Get(&n_features);
  r.Get(&n_obs);
  r.Get(&n_images);
  r.Get(&reserved);
  // Counts the remaining bytes cannot hold are refused before anything is allocated.
  if (n_images > r.left() / 16) {
    return Bad(24, std::to_string(n_images) + " images do not fit in the file");
  }
  if (n_features > r.left() / kFeatureBytes || n_obs > r.left() / kObservationBytes) {
    return Bad(12, std::to_string(n_features) + " features / " + std::to_string(n_obs) +
                       " observations do not fit in the file");
  }
  FeaturesFile file;
  file.images.resize(n_images);
  std::unordered_set<nav::SampleId> ids;
  for (std::uint32_t i = 0; i < n_images; ++i) {
    const std::size_t at = r.at();
    std::int64_t id = 0;
    r.Get(&id);
    r.Get(&file.images[i].frame_number);
    file.images[i].id = static_cast<nav::SampleId>(id);
    if (!ids.insert(file.images[i].id).second) {
      return Bad(at, "image " + std::to_string(i) + " repeats id " + std::to_string(id));
    }
  }
  file.set.features.resize(n_features);
  std::uint64_t seen_obs = 0;
  for (std::uint32_t i = 0; i < n_features; ++i) {
    GlobalFeature& f = file.set.features[i];
    const std::size_t at = r.at();
    std::uint32_t n = 0;
    std::int64_t source = 0;
    if (!r.Get(&f.point[0]) || !r.Get(&f.point[1]) || !r.Get(&f.point[2]) ||
        !r.Get(&f.residual_px) || !r.Get(&f.tracks) || !r.Get(&source) || !r.Get(&n)) {
      return Bad(at, "feature " + std::to_string(i) + ": the file ends inside its record");
    }
    const bool finite = f.point.allFinite();
    if (!finite && !f.point.array().isNaN().all()) {
      return Bad(at, "feature " + std::to_string(i) +
                         ": the point is neither finite nor NaN (not triangulated)");
    }
    if (!(f.residual_px >= 0) || !std::isfinite(f.residual_px)) {
      return Bad(at + 24, "feature " + std::to_string(i) + ": residual_px must be finite, >= 0");
    }
    f.source = static_cast<nav::SampleId>(source);
    if (f.source != nav::kNoSample && ids.count(f.source) == 0) {
      return Bad(at + 32, "feature " + std::to_string(i) + ": source image " +
                              std::to_string(source) + " is not among the file's images");
    }
    if (n > r.left() / kObservationBytes || seen_obs + n > n_obs) {
      return Bad(at + 40, "feature " + std::to_string(i) + ": " + std::to_string(n) +
                              " observations exceed the header's count or the file");
    }
    seen_obs += n;
    f.observations.resize(n);
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::size_t oat = r.at();
      std::int64_t id = 0;
      Observation& o = f.observations[k];
      r.Get(&id);
      r.Get(&o.x);
      r.Get(&o.y);
      o.image = static_cast<nav::SampleId>(id);
      const std::string what =
          "feature " + std::to_string(i) + ": observation " + std::to_string(k);
      if (ids.count(o.image) == 0) {
        return Bad(oat,
                   what + " names image " + std::to_string(id) + ", not among the file's images");
      }
      if (k > 0 && !(f.observations[k - 1].image < o.image)) {
        return Bad(oat, what + ": observations must be sorted by image id, one per image");
      }
      if (!std::isfinite(o.x) || !std::isfinite(o.y)) {
        return Bad(oat + 8, what + ": the pixel is not finite");
      }
    }
  }
  if (seen_obs != n_obs) {
    return Bad(r.at(), "the features hold " + std::to_string(seen_obs) +
                           " observations, the header says " + std::to_string(n_obs));
  }
  if (r.left() != 0) {
    return Bad(r.at(), std::to_string(r.left()) + " bytes after the last feature");
  }
  return file;
}

Status WriteFeatures(const std::filesystem::path& path, const FeaturesFile& file) {
  const std::vector<std::uint8_t> bytes = EncodeFeatures(file);
  return report::WriteTextFile(path, std::string(bytes.begin(), bytes.end()));
}

Result<FeaturesFile> ReadFeatures(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFound("features: " + path.string() + " is not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("features: cannot open " + path.string());
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  if (in.bad()) return IoError("features: reading " + path.string() + " failed");
  Result<FeaturesFile> f = DecodeFeatures(bytes);
  if (!f.ok()) return Status(f.status().code(), path.string() + ": " + f.status().message());
  return f;
}

}  // namespace soi::features
