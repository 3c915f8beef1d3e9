#include "truth_log.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>

#include "soi/common/core/stats.hpp"
#include "soi/common/geometry/transform.hpp"

namespace soi::cli {

Result<std::vector<TruthSample>> ReadTruthLog(const std::string& path) {
  std::ifstream f(path);
  if (!f) return IoError("cannot open truth log " + path);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> cols;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  }
  std::size_t idx[5];
  const char* names[5] = {"t_s", "cam_tx", "cam_ty", "cam_qw", "cam_qz"};
  for (int k = 0; k < 5; ++k) {
    const auto it = std::find(cols.begin(), cols.end(), names[k]);
    if (it == cols.end())
      return ParseError(path + ":1: no column '" + names[k] + "' (a soi-sim --truth-log CSV?)");
    idx[k] = static_cast<std::size_t>(it - cols.begin());
  }
  const std::size_t ct = idx[0], cx = idx[1], cy = idx[2], cw = idx[3], cz = idx[4];
  std::vector<TruthSample> out;
  for (int n = 2; std::getline(f, line); ++n) {
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) {
      char* end = nullptr;
      v.push_back(std::strtod(c.c_str(), &end));
      if (end == c.c_str()) {
        return ParseError(path + ":" + std::to_string(n) + ": column " + std::to_string(v.size()) +
                          ": expected a number, got '" + c + "'");
      }
    }
    if (v.size() < cols.size()) continue;  // a torn last line of a killed simulator
    // Heading of a camera rotated about z only: 2 atan2(qz, qw).
    out.push_back({v[ct], v[cx], v[cy], 2 * std::atan2(v[cz], v[cw])});
  }
  if (out.size() < 2) return ParseError(path + ": fewer than two truth samples");
  return out;
}

TruthSample TruthAt(const std::vector<TruthSample>& truth, double t) {
  auto it = std::lower_bound(truth.begin(), truth.end(), t,
                             [](const TruthSample& s, double v) { return s.t < v; });
  if (it == truth.begin()) return truth.front();
  if (it == truth.end()) return truth.back();
  const TruthSample& b = *it;
  const TruthSample& a = *std::prev(it);
  const double f = (t - a.t) / (b.t - a.t);
  const double dyaw = geom::WrapAngle(b.yaw - a.yaw);
  return {t, a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.yaw + f * dyaw};
}

}  // namespace soi::cli
