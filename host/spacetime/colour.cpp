#include "soi/host/spacetime/colour.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

namespace soi::spacetime {
namespace {

// A colour match between two cameras: values in camera a and camera b, and the grid cell.
struct Match {
  std::array<float, 3> a, b;
  int cell;
};

// v_a ~ alpha * v_b + beta for one channel, by RANSAC over grid-separated pairs.
struct LineFit {
  double alpha = 1, beta = 0;
  int inliers = 0, total = 0;
  double before = 0, after = 0;  // sums of |difference| over the inliers
};

LineFit FitChannel(const std::vector<Match>& m, int ch, const ColourOptions& o,
                   std::mt19937_64& rng) {
  LineFit best;
  best.total = static_cast<int>(m.size());
  if (m.size() < 2) return best;
  std::uniform_int_distribution<std::size_t> pick(0, m.size() - 1);
  auto inlier = [&](const Match& x, double al, double be) {
    return std::abs(x.a[ch] - (al * x.b[ch] + be)) <= o.inlier_levels;
  };
  auto count = [&](double al, double be) {
    int n = 0;
    for (const Match& x : m) n += inlier(x, al, be);
    return n;
  };
  double ba = 1, bb = 0;
  int bn = count(1, 0);
  for (int it = 0; it < o.iterations; ++it) {
    const Match& p = m[pick(rng)];
    const Match* q = nullptr;
    for (int t = 0; t < 20 && !q; ++t) {
      const Match& c = m[pick(rng)];
      if (c.cell != p.cell && std::abs(c.b[ch] - p.b[ch]) > 10) q = &c;
    }
    if (!q) continue;
    const double al = (q->a[ch] - p.a[ch]) / static_cast<double>(q->b[ch] - p.b[ch]);
    if (!(al > 0.3 && al < 3)) continue;
    const double be = p.a[ch] - al * p.b[ch];
    const int n = count(al, be);
    if (n > bn) bn = n, ba = al, bb = be;
  }
  // Orthogonal (total least squares) refit on the inliers: both cameras' values are noisy, and
  // an ordinary fit of one on the other would bias every gain toward 0 (regression dilution),
  // a bias that chaining the pairs would compound.
  std::vector<const Match*> in;
  for (const Match& x : m)
    if (inlier(x, ba, bb)) in.push_back(&x);
  if (in.size() >= 2) {
    double mx = 0, my = 0;
    for (const Match* x : in) mx += x->b[ch], my += x->a[ch];
    mx /= static_cast<double>(in.size()), my /= static_cast<double>(in.size());
    double sxx = 0, syy = 0, sxy = 0;
    for (const Match* x : in) {
      const double dx = x->b[ch] - mx, dy = x->a[ch] - my;
      sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
    }
    if (std::abs(sxy) > 1e-9) {
      ba = (syy - sxx + std::sqrt((syy - sxx) * (syy - sxx) + 4 * sxy * sxy)) / (2 * sxy);
      bb = my - ba * mx;
    }
  }
  // The refitted line's inliers are what the pair reports.
  best.alpha = ba;
  best.beta = bb;
  for (const Match& x : m)
    if (inlier(x, ba, bb)) {
      ++best.inliers;
      best.before += std::abs(x.a[ch] - x.b[ch]);
      best.after += std::abs(x.a[ch] - (ba * x.b[ch] + bb));
    }
  return best;
}

bool Flat(const cv::Mat& img, int x, int y) {
  if (x < 1 || y < 1 || x + 1 >= img.cols || y + 1 >= img.rows) return false;
  for (int c = 0; c < 3; ++c) {
    int lo = 255, hi = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int v = img.at<cv::Vec3b>(y + dy, x + dx)[c];
        lo = std::min(lo, v), hi = std::max(hi, v);
      }
    if (hi - lo >= 16) return false;
  }
  return true;
}

}  // namespace

std::string ColourCorrection::ToString() const {
  std::string s = fmt::format(
      "colour correction: {} camera pairs, RANSAC inliers {:.1f} %, mean |difference| at matches "
      "{:.2f} -> {:.2f} levels\n",
      pairs, 100 * inlier_rate, diff_before, diff_after);
  for (std::size_t c = 0; c < cameras.size(); ++c)
    s += fmt::format("  camera {:2d}: gain {:.3f} {:.3f} {:.3f}, offset {:+.1f} {:+.1f} {:+.1f}\n",
                     c, cameras[c].gain[0], cameras[c].gain[1], cameras[c].gain[2],
                     cameras[c].offset[0], cameras[c].offset[1], cameras[c].offset[2]);
  return s;
}

Result<ColourCorrection> EstimateColourCorrection(const NavigationSpace& space,
                                                  const FrameSource& frames,
                                                  const CorrespondenceFields& fields,
                                                  const ColourOptions& o) {
  std::mt19937_64 rng(o.seed);
  const int fw = fields.width(), fh = fields.height();
  // Matches per ordered camera pair (a < b), from every edge between two cameras.
  std::map<std::pair<int, int>, std::vector<Match>> pairs;
  for (const nav::Edge& e : space.edges()) {
    int ca = space.frame(e.a).camera, cb = space.frame(e.b).camera;
    if (ca == cb) continue;
    nav::SampleId ia = e.a, ib = e.b;
    if (ca > cb) std::swap(ca, cb), std::swap(ia, ib);
    const Field* f = fields.Get(ia, ib);
    if (!f) continue;
    const cv::Mat& A = frames(ia);
    const cv::Mat& B = frames(ib);
    const double sx = static_cast<double>(A.cols) / fw, sy = static_cast<double>(A.rows) / fh;
    std::uniform_int_distribution<int> px(0, fw - 1), py(0, fh - 1);
    std::vector<Match>& out = pairs[{ca, cb}];
    for (int k = 0, tries = 0; k < o.samples_per_edge && tries < 20 * o.samples_per_edge; ++tries) {
      const int x = px(rng), y = py(rng);
      if (!f->reliable.at<std::uint8_t>(y, x)) continue;
      const cv::Vec2s v = f->flow.at<cv::Vec2s>(y, x);
      const double xb = (x + v[0] / 16.0 + 0.5) * sx - 0.5, yb = (y + v[1] / 16.0 + 0.5) * sy - 0.5;
      const int ax = std::clamp(static_cast<int>((x + 0.5) * sx), 0, A.cols - 1);
      const int ay = std::clamp(static_cast<int>((y + 0.5) * sy), 0, A.rows - 1);
      const int bx = static_cast<int>(std::lround(xb)), by = static_cast<int>(std::lround(yb));
      if (bx < 0 || by < 0 || bx >= B.cols || by >= B.rows) continue;
      // Matches on edges are misregistered by a fraction of a pixel into another colour: only
      // flat neighbourhoods (a 3 x 3 range under 16 levels in both frames) are used.
      if (!Flat(A, ax, ay) || !Flat(B, bx, by)) continue;
      const cv::Vec3b pa = A.at<cv::Vec3b>(ay, ax), pb = B.at<cv::Vec3b>(by, bx);
      // Clipped values carry no information on gain.
      bool clipped = false;
      for (int c = 0; c < 3; ++c)
        clipped |= pa[c] >= 254 || pb[c] >= 254 || pa[c] <= 1 || pb[c] <= 1;
      if (clipped) continue;
      out.push_back(
          {{static_cast<float>(pa[0]), static_cast<float>(pa[1]), static_cast<float>(pa[2])},
           {static_cast<float>(pb[0]), static_cast<float>(pb[1]), static_cast<float>(pb[2])},
           (y * o.grid / fh) * o.grid + x * o.grid / fw});
      ++k;
    }
  }
  int cams = 0;
  for (nav::SampleId id = 0; id < space.frame_count(); ++id)
    cams = std::max(cams, space.frame(id).camera + 1);
  ColourCorrection cc;
  cc.cameras.resize(static_cast<std::size_t>(cams));
  // Per channel: the reference's colour of camera c's value v is g_c v + o_c. A match between
  // cameras a and b says g_a v_a + o_a = g_b v_b + o_b; with the pair's fit v_a = al v_b + be
  // that is g_b = al g_a and o_b = g_a be + o_a, each weighted by the pair's inliers.
  long inl = 0, tot = 0;
  double before = 0, after = 0;
  std::vector<std::vector<int>> linked(static_cast<std::size_t>(cams));
  for (int ch = 0; ch < 3; ++ch) {
    Eigen::MatrixXd A =
        Eigen::MatrixXd::Zero(2 * static_cast<Eigen::Index>(pairs.size()) + 2, 2 * cams);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(A.rows());
    int row = 0;
    for (const auto& [key, m] : pairs) {
      const LineFit f = FitChannel(m, ch, o, rng);
      inl += f.inliers, tot += f.total, before += f.before, after += f.after;
      if (f.inliers < 10) continue;
      if (ch == 0) {
        linked[static_cast<std::size_t>(key.first)].push_back(key.second);
        linked[static_cast<std::size_t>(key.second)].push_back(key.first);
      }
      const double w = std::sqrt(static_cast<double>(f.inliers));
      const int a = key.first, b = key.second;
      // g_b - al g_a = 0 (scaled to levels), o_b - o_a - be g_a = 0.
      A(row, 2 * b) = 255 * w, A(row, 2 * a) = -255 * f.alpha * w, ++row;
      A(row, 2 * b + 1) = w, A(row, 2 * a + 1) = -w, A(row, 2 * a) = -f.beta * w, ++row;
    }
    // The reference: g_0 = 1, o_0 = 0, held firmly.
    A(row, 0) = 1e6, rhs(row) = 1e6, ++row;
    A(row, 1) = 1e6, ++row;
    const Eigen::VectorXd x = A.topRows(row).colPivHouseholderQr().solve(rhs.head(row));
    for (int c = 0; c < cams; ++c) {
      cc.cameras[static_cast<std::size_t>(c)].gain[static_cast<std::size_t>(ch)] = x(2 * c);
      cc.cameras[static_cast<std::size_t>(c)].offset[static_cast<std::size_t>(ch)] = x(2 * c + 1);
    }
  }
  // Every camera must be reachable from the reference through fitted pairs.
  std::vector<bool> seen(static_cast<std::size_t>(cams), false);
  std::vector<int> stack = {0};
  seen[0] = true;
  while (!stack.empty()) {
    const int c = stack.back();
    stack.pop_back();
    for (int d : linked[static_cast<std::size_t>(c)])
      if (!seen[static_cast<std::size_t>(d)])
        seen[static_cast<std::size_t>(d)] = true, stack.push_back(d);
  }
  for (int c = 0; c < cams; ++c)
    if (!seen[static_cast<std::size_t>(c)])
      return FailedPrecondition(fmt::format(
          "colour correction: camera {} shares too few reliable correspondences with the others "
          "(fewer than 10 RANSAC inliers on every edge); check that it sees the scene, or turn "
          "colour correction off",
          c));
  cc.pairs = static_cast<int>(pairs.size());
  cc.inlier_rate = tot > 0 ? static_cast<double>(inl) / tot : 0;
  cc.diff_before = inl > 0 ? before / inl : 0;
  cc.diff_after = inl > 0 ? after / inl : 0;
  return cc;
}

}  // namespace soi::spacetime
