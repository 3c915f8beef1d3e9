// Feature globalization (globalize.hpp). OpenCV does the image work (Shi-Tomasi detection,
// pyramidal Lucas-Kanade); the propagation over the capture plane, the candidate search, the
// greedy labelling and the triangulation are this project's (no library offers them: they are
// the I3D 2003 paper's method).
#include "soi/host/features/globalize.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <list>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <queue>
#include <string>
#include <unordered_map>
#include <utility>

#include "soi/common/navspace/delaunay2.hpp"

namespace soi::features {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Grey pyramids of the images, least recently used evicted beyond `capacity`.
class PyramidCache {
 public:
  PyramidCache(const ImageLoader& load, const GlobalizeOptions& o, std::size_t capacity, int width,
               int height)
      : load_(&load),
        options_(&o),
        capacity_(std::max<std::size_t>(capacity, 2)),
        width_(width),
        height_(height) {}

  // The pyramid of image `index`, or the load's error.
  Result<const std::vector<cv::Mat>*> Get(std::size_t index, GlobalizeStats* stats) {
    auto it = where_.find(index);
    if (it != where_.end()) {
      order_.splice(order_.begin(), order_, it->second);
      return &it->second->second;
    }
    Result<image::Image> img = (*load_)(index);
    if (!img.ok()) return img.status();
    ++stats->decodes;
    if (img->width() != width_ || img->height() != height_) {
      return InvalidArgument("features: image " + std::to_string(index) + " is " +
                             std::to_string(img->width()) + " x " + std::to_string(img->height()) +
                             ", the camera's " + std::to_string(width_) + " x " +
                             std::to_string(height_));
    }
    cv::Mat grey;
    const cv::Mat m = img->AsMat();
    if (img->format() == image::PixelFormat::kRgb8) {
      cv::cvtColor(m, grey, cv::COLOR_RGB2GRAY);
    } else if (img->format() == image::PixelFormat::kGray8) {
      grey = m;
    } else {
      return InvalidArgument("features: image " + std::to_string(index) +
                             " is neither RGB8 nor grey8");
    }
    if (order_.size() >= capacity_) {
      where_.erase(order_.back().first);
      order_.pop_back();
    }
    order_.emplace_front(index, std::vector<cv::Mat>{});
    cv::buildOpticalFlowPyramid(grey, order_.front().second,
                                cv::Size(options_->klt_window, options_->klt_window),
                                options_->klt_levels, /*withDerivatives=*/false);
    where_[index] = order_.begin();
    return &order_.front().second;
  }

 private:
  const ImageLoader* load_;
  const GlobalizeOptions* options_;
  std::size_t capacity_;
  int width_, height_;
  std::list<std::pair<std::size_t, std::vector<cv::Mat>>> order_;
  std::unordered_map<std::size_t, decltype(order_)::iterator> where_;
};

// One observation of one track.
struct TrackObs {
  std::int32_t track;
  std::int32_t image;  // index into the images
  float x, y;
};

// A label's observation in one image: the mean of `n` tracks' positions there.
struct LabelObs {
  std::int32_t image;
  float x, y;
  std::int32_t n;
};

// A grid cell's key in a hash of cells (the sources' spacing, the candidates' epsilon).
std::uint64_t CellKey(std::int64_t cx, std::int64_t cy) {
  return (static_cast<std::uint64_t>(cx) << 32) ^ static_cast<std::uint32_t>(cy);
}

// Greedy subset at least `spacing` apart, in the given order (capture order keeps it local).
std::vector<std::size_t> PickSources(std::span<const FeatureImage> images, double spacing) {
  std::vector<std::size_t> picked;
  if (!(spacing > 0)) {
    picked.resize(images.size());
    std::iota(picked.begin(), picked.end(), std::size_t{0});
    return picked;
  }
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid;
  const auto cell = [&](const geom::Vec2d& p, int dx, int dy) {
    return CellKey(static_cast<std::int64_t>(std::floor(p.x() / spacing)) + dx,
                   static_cast<std::int64_t>(std::floor(p.y() / spacing)) + dy);
  };
  for (std::size_t i = 0; i < images.size(); ++i) {
    const geom::Vec2d& p = images[i].plane_position;
    bool near = false;
    for (int dy = -1; dy <= 1 && !near; ++dy) {
      for (int dx = -1; dx <= 1 && !near; ++dx) {
        auto it = grid.find(cell(p, dx, dy));
        if (it == grid.end()) continue;
        for (std::size_t j : it->second) {
          if ((images[j].plane_position - p).norm() < spacing) {
            near = true;
            break;
          }
        }
      }
    }
    if (near) continue;
    picked.push_back(i);
    grid[cell(p, 0, 0)].push_back(i);
  }
  return picked;
}

}  // namespace

Status GlobalizeOptions::Validate() const {
  const auto bad = [](const std::string& what) { return InvalidArgument("features: " + what); };
  if (!(source_spacing_m >= 0)) return bad("source_spacing_m must be >= 0");
  if (features_per_source < 1) return bad("features_per_source must be >= 1");
  if (!(quality_level > 0 && quality_level < 1)) return bad("quality_level must be in (0, 1)");
  if (!(min_distance_px >= 1)) return bad("min_distance_px must be >= 1");
  if (!(rim_margin_px >= 0)) return bad("rim_margin_px must be >= 0");
  if (!(radius_m > 0)) return bad("radius_m must be > 0");
  if (max_hops < 1) return bad("max_hops must be >= 1");
  if (klt_window < 5 || klt_window % 2 == 0) return bad("klt_window must be odd and >= 5");
  if (klt_levels < 0 || klt_levels > 6) return bad("klt_levels must be in 0..6");
  if (!(fb_max_px > 0)) return bad("fb_max_px must be > 0");
  if (!(min_eigen >= 0)) return bad("min_eigen must be >= 0");
  if (!(min_ncc >= -1 && min_ncc <= 1)) return bad("min_ncc must be in [-1, 1]");
  if (!(epsilon_px > 0)) return bad("epsilon_px must be > 0");
  if (min_images < 2) return bad("min_images must be >= 2");
  if (!(max_residual_px > 0)) return bad("max_residual_px must be > 0");
  if (!(min_triangulation_deg >= 0 && min_triangulation_deg < 90)) {
    return bad("min_triangulation_deg must be in [0, 90)");
  }
  if (cache_images < 2) return bad("cache_images must be >= 2");
  return Status::Ok();
}

void Triangulate(const camera::CameraModel& camera,
                 const std::function<const geom::SE3d*(nav::SampleId)>& pose_of,
                 const GlobalizeOptions& options, GlobalFeature* f) {
  f->point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  f->residual_px = 0;
  struct RayObs {
    const geom::SE3d* T;
    Eigen::Vector2d px;
    Eigen::Vector3d centre, dir;  // world
    std::size_t at;               // index in f->observations
  };
  std::vector<RayObs> rays;
  for (std::size_t k = 0; k < f->observations.size(); ++k) {
    const Observation& o = f->observations[k];
    const geom::SE3d* T = pose_of(o.image);
    camera::Ray ray;
    if (T == nullptr || !camera.Unproject({o.x, o.y}, &ray)) continue;
    rays.push_back({T, {o.x, o.y}, *T * ray.origin, T->rotationMatrix() * ray.direction, k});
  }
  const std::size_t keep_min =
      std::max<std::size_t>(2, static_cast<std::size_t>(options.min_images));
  const double cos_min = std::cos(options.min_triangulation_deg * M_PI / 180.0);
  Eigen::Vector3d X = Eigen::Vector3d::Zero();
  while (rays.size() >= keep_min) {
    // The rays must not be (nearly) parallel: the widest angle between two of them.
    double cos_widest = 1;
    for (std::size_t a = 0; a < rays.size(); ++a) {
      for (std::size_t b = a + 1; b < rays.size(); ++b) {
        cos_widest = std::min(cos_widest, rays[a].dir.dot(rays[b].dir));
      }
    }
    if (cos_widest > cos_min) return;
    // Linear: the point nearest to every ray.
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (const RayObs& r : rays) {
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - r.dir * r.dir.transpose();
      A += P;
      b += P * r.centre;
    }
    X = A.ldlt().solve(b);
    if (!X.allFinite()) return;
    // Gauss-Newton on the pixel residuals.
    std::vector<double> res(rays.size());
    bool projected = true;
    for (int it = 0; it < 6; ++it) {
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      projected = true;
      for (std::size_t k = 0; k < rays.size(); ++k) {
        const Eigen::Matrix3d Rt = rays[k].T->rotationMatrix().transpose();
        const Eigen::Vector3d pc = Rt * (X - rays[k].T->translation());
        Eigen::Vector2d px;
        camera::RowJacobian23 J;
        if (!camera.ProjectJacobian(pc, &px, &J, nullptr)) {
          projected = false;
          break;
        }
        const Eigen::Vector2d r = px - rays[k].px;
        res[k] = r.norm();
        const Eigen::Matrix<double, 2, 3> Jw = J * Rt;
        H += Jw.transpose() * Jw;
        g += Jw.transpose() * r;
      }
      if (!projected) break;
      const Eigen::Vector3d step = -H.ldlt().solve(g);
      if (!step.allFinite()) break;
      X += step;
      if (step.norm() < 1e-7) break;
    }
    if (!projected) return;
    // Residuals at the final point.
    double ss = 0;
    std::size_t worst = 0;
    for (std::size_t k = 0; k < rays.size(); ++k) {
      const Eigen::Vector3d pc =
          rays[k].T->rotationMatrix().transpose() * (X - rays[k].T->translation());
      Eigen::Vector2d px;
      if (!camera.Project(pc, &px)) return;
      res[k] = (px - rays[k].px).norm();
      ss += res[k] * res[k];
      if (res[k] > res[worst]) worst = k;
    }
    const double rms = std::sqrt(ss / static_cast<double>(rays.size()));
    if (rms <= options.max_residual_px) {
      // Every kept ray sees the point in front of it.
      for (const RayObs& r : rays) {
        if (r.dir.dot(X - r.centre) <= 0) return;
      }
      f->point = X;
      f->residual_px = static_cast<float>(rms);
      // Observations the solve dropped (a drifted track) leave the feature.
      std::vector<Observation> kept;
      kept.reserve(rays.size());
      for (const RayObs& r : rays) kept.push_back(f->observations[r.at]);
      f->observations = std::move(kept);
      return;
    }
    rays.erase(rays.begin() + static_cast<std::ptrdiff_t>(worst));
  }
}

Result<FeatureSet> Globalize(const camera::CameraModel& camera,
                             std::span<const FeatureImage> images, const ImageLoader& load,
                             const GlobalizeOptions& o, GlobalizeStats* stats_out,
                             const ProgressFn& progress) {
  if (Status s = o.Validate(); !s.ok()) return s;
  if (images.size() < 2) return InvalidArgument("features: at least two images are needed");
  std::unordered_map<nav::SampleId, std::size_t> index_of;
  std::vector<nav::Sample2> samples;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const FeatureImage& im = images[i];
    if (!im.plane_position.allFinite() || !im.T_world_camera.translation().allFinite()) {
      return InvalidArgument("features: image " + std::to_string(im.id) + " has a non-finite pose");
    }
    if (!index_of.emplace(im.id, i).second) {
      return InvalidArgument("features: image id " + std::to_string(im.id) + " appears twice");
    }
    samples.push_back({static_cast<nav::SampleId>(i), im.plane_position});
  }
  GlobalizeStats local;
  GlobalizeStats& st = stats_out != nullptr ? *stats_out : local;
  st = GlobalizeStats{};
  st.images = images.size();

  nav::Delaunay2 plane;
  plane.insert(samples);
  // Duplicated positions share a vertex: an image at the same place as another is reached
  // through it (its own neighbours are its owner's).
  // Images at one place share a vertex (a cart that stood still): each is a neighbour of the
  // others there and of the vertex's Delaunay neighbours, so the propagation reaches them all.
  std::unordered_map<std::size_t, std::vector<std::size_t>> at_vertex;  // owner -> its aliases
  for (const nav::DuplicateMerge& m : plane.duplicates()) {
    at_vertex[static_cast<std::size_t>(m.vertex)].push_back(static_cast<std::size_t>(m.alias));
  }
  const auto neighbours = [&](std::size_t i) {
    const auto owner = static_cast<std::size_t>(plane.vertexOf(static_cast<nav::SampleId>(i)));
    std::vector<std::size_t> out;
    const auto add_vertex = [&](std::size_t v) {
      if (v != i) out.push_back(v);
      auto it = at_vertex.find(v);
      if (it == at_vertex.end()) return;
      for (std::size_t a : it->second) {
        if (a != i) out.push_back(a);
      }
    };
    add_vertex(owner);
    for (nav::SampleId n : plane.neighbours(static_cast<nav::SampleId>(owner))) {
      add_vertex(static_cast<std::size_t>(n));
    }
    return out;
  };

  // The valid region, shrunk by the rim margin: where corners are detected and tracks live.
  const int W = camera.width(), H = camera.height();
  cv::Mat1b inner(H, W, std::uint8_t{0});
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) inner(y, x) = camera.IsValid({x, y}) ? 255 : 0;
  }
  if (o.rim_margin_px > 0) {
    const int r = static_cast<int>(std::ceil(o.rim_margin_px));
    cv::erode(inner, inner,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  }
  const auto inside = [&](float x, float y) {
    const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
    return xi >= 0 && yi >= 0 && xi < W && yi < H && inner(yi, xi) != 0;
  };

  const std::vector<std::size_t> sources = PickSources(images, o.source_spacing_m);
  st.sources = sources.size();
  PyramidCache cache(load, o, static_cast<std::size_t>(o.cache_images), W, H);
  std::vector<TrackObs> obs;
  std::int32_t next_track = 0;
  std::vector<nav::SampleId> track_source;
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  const cv::Size win(o.klt_window, o.klt_window);

  std::size_t done = 0;
  for (std::size_t s : sources) {
    // 1. Detection.
    auto t0 = Clock::now();
    auto pyr_s = cache.Get(s, &st);
    if (!pyr_s.ok()) {
      return Status(pyr_s.status().code(), "features: image " + std::to_string(images[s].id) +
                                               ": " + pyr_s.status().message());
    }
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack((**pyr_s)[0], corners, o.features_per_source, o.quality_level,
                            o.min_distance_px, inner, 3, false);
    st.detected += corners.size();
    st.seconds_detect += Since(t0);
    t0 = Clock::now();
    // The source's tree of shortest paths over the Delaunay edges, within radius and hops.
    struct Node {
      std::size_t parent;
      int hops;
      double dist;
    };
    std::unordered_map<std::size_t, Node> tree;
    std::vector<std::size_t> order;
    using QItem = std::pair<double, std::size_t>;
    std::priority_queue<QItem, std::vector<QItem>, std::greater<>> queue;
    tree[s] = {s, 0, 0.0};
    queue.push({0.0, s});
    std::unordered_map<std::size_t, bool> settled;
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (settled[u]) continue;
      settled[u] = true;
      order.push_back(u);
      const Node nu = tree[u];
      if (nu.hops >= o.max_hops) continue;
      for (const std::size_t v : neighbours(u)) {
        if (settled[v]) continue;
        if ((images[v].plane_position - images[s].plane_position).norm() > o.radius_m) continue;
        const double dv = d + (images[v].plane_position - images[u].plane_position).norm();
        auto it = tree.find(v);
        if (it == tree.end() || dv < it->second.dist) {
          tree[v] = {u, nu.hops + 1, dv};
          queue.push({dv, v});
        }
      }
    }
    // 2. Propagation: the live tracks at each image of the tree, parent before child.
    std::unordered_map<std::size_t, std::pair<std::vector<std::int32_t>, std::vector<cv::Point2f>>>
        alive;
    auto& root = alive[s];
    for (const cv::Point2f& c : corners) {
      root.first.push_back(next_track);
      root.second.push_back(c);
      obs.push_back({next_track, static_cast<std::int32_t>(s), c.x, c.y});
      track_source.push_back(images[s].id);
      ++next_track;
    }
    // Each track's rays so far (the normal equations of the point nearest to them): a step
    // whose pixel no longer fits one scene point with the earlier ones stops the track (drift,
    // a corner sliding along an occluding edge). The poses are the run's, as a real host has.
    struct Rays {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      Eigen::Vector3d first_dir = Eigen::Vector3d::Zero();
      cv::Point2f first_px;
      std::size_t first_image = 0;
    };
    std::unordered_map<std::int32_t, Rays> rays_of;
    const auto world_ray = [&](std::size_t image, const cv::Point2f& px, Eigen::Vector3d* centre,
                               Eigen::Vector3d* dir) {
      camera::Ray ray;
      if (!camera.Unproject({px.x, px.y}, &ray)) return false;
      const geom::SE3d& T = images[image].T_world_camera;
      *centre = T * ray.origin;
      *dir = T.rotationMatrix() * ray.direction;
      return true;
    };
    const auto reprojection = [&](std::size_t image, const Eigen::Vector3d& X,
                                  const cv::Point2f& px) {
      const geom::SE3d& T = images[image].T_world_camera;
      Eigen::Vector2d q;
      if (!camera.Project(T.inverse() * X, &q)) return std::numeric_limits<double>::infinity();
      return (q - Eigen::Vector2d(px.x, px.y)).norm();
    };
    const double gate_cos = std::cos(0.5 * o.min_triangulation_deg * M_PI / 180.0);
    const double gate_px = 2 * o.max_residual_px;
    // Each track's patch in the source: a step whose patch no longer looks like it stops the
    // track (a corner made by two surfaces at different depths, a highlight sliding over a
    // glossy surface: both track smoothly, neither is one scene point).
    const int pw = o.klt_window;
    std::unordered_map<std::int32_t, cv::Mat> patch_of;
    const auto patch = [&](const cv::Mat& grey, const cv::Point2f& at) {
      cv::Mat p;
      cv::getRectSubPix(grey, cv::Size(pw, pw), at, p, CV_32F);
      return p;
    };
    const auto ncc = [&](const cv::Mat& a, const cv::Mat& b) {
      cv::Mat r;
      cv::matchTemplate(a, b, r, cv::TM_CCOEFF_NORMED);
      return static_cast<double>(r.at<float>(0, 0));
    };
    for (std::size_t i = 0; i < corners.size(); ++i) {
      patch_of[root.first[i]] = patch((**pyr_s)[0], corners[i]);
      Rays& r = rays_of[root.first[i]];
      Eigen::Vector3d c0, d0;
      if (!world_ray(s, corners[i], &c0, &d0)) continue;
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d0 * d0.transpose();
      r.A = P;
      r.b = P * c0;
      r.first_dir = d0;
      r.first_px = corners[i];
      r.first_image = s;
    }
    std::vector<cv::Point2f> fwd, back;
    std::vector<std::uint8_t> status_f, status_b;
    std::vector<float> eig_f, err_b;
    for (std::size_t k = 1; k < order.size(); ++k) {
      const std::size_t c = order[k];
      const std::size_t p = tree[c].parent;
      auto pit = alive.find(p);
      if (pit == alive.end() || pit->second.second.empty()) continue;
      auto pyr_p = cache.Get(p, &st);
      if (!pyr_p.ok()) return pyr_p.status();
      const std::vector<cv::Mat> parent_pyr = **pyr_p;  // headers: the cache may evict it
      auto pyr_c = cache.Get(c, &st);
      if (!pyr_c.ok()) {
        return Status(pyr_c.status().code(), "features: image " + std::to_string(images[c].id) +
                                                 ": " + pyr_c.status().message());
      }
      const std::vector<cv::Point2f>& from = pit->second.second;
      cv::calcOpticalFlowPyrLK(parent_pyr, **pyr_c, from, fwd, status_f, eig_f, win, o.klt_levels,
                               term, cv::OPTFLOW_LK_GET_MIN_EIGENVALS, 0);
      back = from;
      cv::calcOpticalFlowPyrLK(**pyr_c, parent_pyr, fwd, back, status_b, err_b, win, o.klt_levels,
                               term, cv::OPTFLOW_USE_INITIAL_FLOW, 0);
      ++st.steps;
      auto& next = alive[c];
      for (std::size_t i = 0; i < from.size(); ++i) {
        if (!status_f[i] || !status_b[i] || !inside(fwd[i].x, fwd[i].y)) {
          ++st.stopped_rim;
          continue;
        }
        const float fbx = back[i].x - from[i].x, fby = back[i].y - from[i].y;
        if (!(std::sqrt(fbx * fbx + fby * fby) <= o.fb_max_px)) {
          ++st.stopped_drift;
          continue;
        }
        if (!(eig_f[i] >= o.min_eigen)) {
          ++st.stopped_texture;
          continue;
        }
        const std::int32_t t = pit->second.first[i];
        if (o.min_ncc > -1 && !(ncc(patch_of[t], patch((**pyr_c)[0], fwd[i])) >= o.min_ncc)) {
          ++st.stopped_appearance;
          continue;
        }
        Rays& r = rays_of[t];
        Eigen::Vector3d cc, dc;
        if (!world_ray(c, fwd[i], &cc, &dc)) {
          ++st.stopped_rim;
          continue;
        }
        const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - dc * dc.transpose();
        const Eigen::Matrix3d A = r.A + P;
        const Eigen::Vector3d bb = r.b + P * cc;
        if (dc.dot(r.first_dir) < gate_cos) {
          const Eigen::Vector3d X = A.ldlt().solve(bb);
          if (!X.allFinite() || reprojection(c, X, fwd[i]) > gate_px ||
              reprojection(r.first_image, X, r.first_px) > gate_px) {
            ++st.stopped_geometry;
            continue;
          }
        }
        r.A = A;
        r.b = bb;
        next.first.push_back(t);
        next.second.push_back(fwd[i]);
        obs.push_back({t, static_cast<std::int32_t>(c), fwd[i].x, fwd[i].y});
      }
    }
    st.seconds_track += Since(t0);
    ++done;
    if (progress) progress(done, sources.size());
  }
  st.tracks = static_cast<std::size_t>(next_track);
  st.observations = obs.size();

  // 3. Candidates: observations of different tracks within epsilon in one image.
  auto t0 = Clock::now();
  std::sort(obs.begin(), obs.end(), [](const TrackObs& a, const TrackObs& b) {
    return a.image != b.image ? a.image < b.image : a.track < b.track;
  });
  struct Vote {
    std::int32_t votes = 0;
    float dist = 0;
  };
  std::unordered_map<std::uint64_t, Vote> votes;
  const double eps = o.epsilon_px;
  if (o.merge) {
    std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid;
    for (std::size_t a = 0; a < obs.size();) {
      std::size_t b = a;
      while (b < obs.size() && obs[b].image == obs[a].image) ++b;
      grid.clear();
      for (std::size_t i = a; i < b; ++i) {
        const auto cx = static_cast<std::int64_t>(std::floor(obs[i].x / eps));
        const auto cy = static_cast<std::int64_t>(std::floor(obs[i].y / eps));
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            auto it = grid.find(CellKey(cx + dx, cy + dy));
            if (it == grid.end()) continue;
            for (std::size_t j : it->second) {
              if (obs[j].track == obs[i].track) continue;
              const float ex = obs[i].x - obs[j].x, ey = obs[i].y - obs[j].y;
              const float d = std::sqrt(ex * ex + ey * ey);
              if (d > eps) continue;
              const auto lo = static_cast<std::uint32_t>(std::min(obs[i].track, obs[j].track));
              const auto hi = static_cast<std::uint32_t>(std::max(obs[i].track, obs[j].track));
              Vote& v = votes[(static_cast<std::uint64_t>(lo) << 32) | hi];
              ++v.votes;
              v.dist += d;
            }
          }
        }
        grid[CellKey(cx, cy)].push_back(i);
      }
      a = b;
    }
  }
  st.candidate_pairs = votes.size();

  // 4. Greedy labelling, best-first.
  std::vector<std::pair<std::uint64_t, Vote>> pairs(votes.begin(), votes.end());
  votes.clear();
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) {
    if (a.second.votes != b.second.votes) return a.second.votes > b.second.votes;
    const float da = a.second.dist / static_cast<float>(a.second.votes);
    const float db = b.second.dist / static_cast<float>(b.second.votes);
    return da != db ? da < db : a.first < b.first;
  });
  const auto n_tracks = static_cast<std::size_t>(next_track);
  std::vector<std::int32_t> parent(n_tracks);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<std::vector<LabelObs>> label(n_tracks);
  std::vector<std::uint32_t> merged_tracks(n_tracks, 1);
  {
    std::vector<std::vector<TrackObs>> by_track(n_tracks);
    for (const TrackObs& t : obs) by_track[static_cast<std::size_t>(t.track)].push_back(t);
    for (std::size_t t = 0; t < n_tracks; ++t) {
      auto& v = by_track[t];
      std::sort(v.begin(), v.end(),
                [](const TrackObs& a, const TrackObs& b) { return a.image < b.image; });
      label[t].reserve(v.size());
      for (const TrackObs& q : v) label[t].push_back({q.image, q.x, q.y, 1});
    }
  }
  obs.clear();
  obs.shrink_to_fit();
  const auto find = [&](std::int32_t x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  };
  const auto by_image = [](const LabelObs& a, const LabelObs& b) { return a.image < b.image; };
  const double conflict2 = 4 * eps * eps;
  std::vector<LabelObs> merged;
  for (const auto& [key, vote] : pairs) {
    std::int32_t a = find(static_cast<std::int32_t>(key >> 32));
    std::int32_t b = find(static_cast<std::int32_t>(key & 0xffffffffu));
    if (a == b) continue;
    auto* la = &label[static_cast<std::size_t>(a)];
    auto* lb = &label[static_cast<std::size_t>(b)];
    if (la->size() < lb->size()) {
      std::swap(a, b);
      std::swap(la, lb);
    }
    // No label with two different positions in one image.
    bool conflict = false;
    for (const LabelObs& q : *lb) {
      auto it = std::lower_bound(la->begin(), la->end(), q, by_image);
      if (it == la->end() || it->image != q.image) continue;
      const float ex = it->x - q.x, ey = it->y - q.y;
      if (ex * ex + ey * ey > conflict2) {
        conflict = true;
        break;
      }
    }
    if (conflict) {
      ++st.refused_merges;
      continue;
    }
    merged.clear();
    merged.reserve(la->size() + lb->size());
    std::size_t i = 0, j = 0;
    while (i < la->size() || j < lb->size()) {
      if (j == lb->size() || (i < la->size() && (*la)[i].image < (*lb)[j].image)) {
        merged.push_back((*la)[i++]);
      } else if (i == la->size() || (*lb)[j].image < (*la)[i].image) {
        merged.push_back((*lb)[j++]);
      } else {
        const LabelObs& p = (*la)[i++];
        const LabelObs& q = (*lb)[j++];
        const auto n = static_cast<float>(p.n + q.n);
        merged.push_back(
            {p.image, (p.x * static_cast<float>(p.n) + q.x * static_cast<float>(q.n)) / n,
             (p.y * static_cast<float>(p.n) + q.y * static_cast<float>(q.n)) / n, p.n + q.n});
      }
    }
    la->swap(merged);
    lb->clear();
    lb->shrink_to_fit();
    parent[static_cast<std::size_t>(b)] = a;
    merged_tracks[static_cast<std::size_t>(a)] += merged_tracks[static_cast<std::size_t>(b)];
    ++st.merges;
  }
  st.seconds_label = Since(t0);

  // 5. Triangulation of the labels seen in enough images.
  t0 = Clock::now();
  FeatureSet out;
  const auto pose_of = [&](nav::SampleId id) -> const geom::SE3d* {
    auto it = index_of.find(id);
    return it == index_of.end() ? nullptr : &images[it->second].T_world_camera;
  };
  for (std::size_t t = 0; t < n_tracks; ++t) {
    if (parent[t] != static_cast<std::int32_t>(t)) continue;
    const auto& l = label[t];
    if (l.size() < static_cast<std::size_t>(o.min_images)) continue;
    GlobalFeature f;
    f.tracks = merged_tracks[t];
    f.source = track_source[t];
    f.observations.reserve(l.size());
    for (const LabelObs& q : l) {
      f.observations.push_back({images[static_cast<std::size_t>(q.image)].id, q.x, q.y});
    }
    std::sort(f.observations.begin(), f.observations.end(),
              [](const Observation& a, const Observation& b) { return a.image < b.image; });
    Triangulate(camera, pose_of, o, &f);
    st.triangulated += f.triangulated() ? 1 : 0;
    out.features.push_back(std::move(f));
  }
  st.labels = out.features.size();
  st.seconds_triangulate = Since(t0);
  return out;
}

}  // namespace soi::features
