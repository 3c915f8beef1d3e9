#include "soi/host/spacetime/render.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <thread>

namespace soi::spacetime {
namespace {

// One vertex frame warped toward the virtual camera: colours, confidence (0 where nothing
// landed) per output pixel.
struct Warped {
  cv::Mat sampled;  // CV_8UC3: v_i sampled where each output pixel's colour comes from
  cv::Mat conf;     // CV_32F, 0 where nothing landed
  std::array<float, 3> gain{1, 1, 1}, offset{0, 0, 0};  // the camera's colour correction
};

// The image read as if moved by -d pixels: out(x) = in(x + d).
cv::Mat Shifted(const cv::Mat& in, const geom::Vec2d& d) {
  if (d.squaredNorm() < 1e-12) return in;
  const cv::Matx23d m(1, 0, d.x(), 0, 1, d.y());
  cv::Mat out;
  cv::warpAffine(in, out, m, in.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

}  // namespace

const char* MethodName(Method m) {
  switch (m) {
    case Method::kSpacetime: return "spacetime tetrahedra";
    case Method::kNearest: return "nearest frame";
    case Method::kCrossFade: return "cross-fade";
  }
  return "?";
}

SpacetimeRenderer::SpacetimeRenderer(const NavigationSpace& space, FrameSource frames,
                                     const CorrespondenceFields* fields,
                                     const ColourCorrection* colours)
    : space_(&space), frames_(std::move(frames)), fields_(fields), colours_(colours) {}

cv::Mat SpacetimeRenderer::Corrected(nav::SampleId id, bool correct) const {
  const cv::Mat& src = frames_(id);
  cv::Mat f;
  if (!correct || !colours_) {
    src.convertTo(f, CV_32FC3);
    return f;
  }
  const ColourModel& m = colours_->cameras.at(static_cast<std::size_t>(space_->frame(id).camera));
  src.convertTo(f, CV_32FC3);
  cv::multiply(f, cv::Scalar(m.gain[0], m.gain[1], m.gain[2]), f);
  cv::add(f, cv::Scalar(m.offset[0], m.offset[1], m.offset[2]), f);
  return f;
}

Result<SpacetimeFrame> SpacetimeRenderer::Render(const NavPoint& p,
                                                 const SpacetimeRenderOptions& o) const {
  SpacetimeFrame out;
  out.where = space_->Locate(p);
  if (out.where.size == 0) return FailedPrecondition("spacetime render: the space is empty");
  const cv::Mat& f0 = frames_(out.where.ids[0]);
  const int W = f0.cols, H = f0.rows;
  const int cx = static_cast<int>(std::lround(o.crop * W)),
            cy = static_cast<int>(std::lround(o.crop * H));
  out.crop = cv::Rect(cx, cy, W - 2 * cx, H - 2 * cy);
  cv::Mat acc;
  // A camera's panning offset; the warp's output moves by the weighted mean one.
  auto pan = [&](nav::SampleId id) {
    const auto c = static_cast<std::size_t>(space_->frame(id).camera);
    return c < pans_.size() ? pans_[c] : geom::Vec2d::Zero();
  };
  geom::Vec2d mean_pan = geom::Vec2d::Zero();
  for (int k = 0; k < out.where.size; ++k)
    mean_pan += out.where.weights[static_cast<std::size_t>(k)] *
                pan(out.where.ids[static_cast<std::size_t>(k)]);
  if (o.method == Method::kNearest) {
    const nav::SampleId id = space_->Nearest(p);
    acc = Shifted(Corrected(id, o.colour_correction), pan(id));
  } else if (o.method == Method::kCrossFade) {
    acc = cv::Mat::zeros(H, W, CV_32FC3);
    for (int k = 0; k < out.where.size; ++k)
      if (out.where.weights[k] > 0)
        cv::scaleAdd(
            Shifted(Corrected(out.where.ids[k], o.colour_correction), pan(out.where.ids[k])),
            out.where.weights[k], acc, acc);
  } else {
    if (!fields_) return FailedPrecondition("spacetime render: no correspondence fields");
    const int n = out.where.size;
    std::vector<Warped> warped(static_cast<std::size_t>(n));
    const int fw = fields_->width(), fh = fields_->height();
    const double sx = static_cast<double>(W) / fw, sy = static_cast<double>(H) / fh;
    auto warp = [&](int i) {
      Warped& q = warped[static_cast<std::size_t>(i)];
      const nav::SampleId vi = out.where.ids[static_cast<std::size_t>(i)];
      const double wi = out.where.weights[static_cast<std::size_t>(i)];
      q.conf = cv::Mat::zeros(H, W, CV_32F);
      if (wi <= 0) return;
      // Eq. 5.1's field at the flow resolution: D = sum_j w_j m_ij, with the depth key and the
      // confidence of every pixel of v_i.
      cv::Mat D = cv::Mat::zeros(fh, fw, CV_32FC2), key = cv::Mat::zeros(fh, fw, CV_32F);
      cv::Mat conf(fh, fw, CV_32F, cv::Scalar(1));
      const geom::Vec2d ci = space_->camera_coords(space_->frame(vi).camera);
      bool any_space = false;
      for (int j = 0; j < n; ++j) {
        const double wj = out.where.weights[static_cast<std::size_t>(j)];
        const nav::SampleId vj = out.where.ids[static_cast<std::size_t>(j)];
        if (j == i || wj <= 0 || vj == vi) continue;
        const Field* m = fields_->Get(vi, vj);
        if (!m) continue;
        geom::Vec2d d = space_->camera_coords(space_->frame(vj).camera) - ci;
        const bool space_edge = d.norm() > 1e-9;
        if (space_edge) d.normalize();
        any_space |= space_edge;
        for (int y = 0; y < fh; ++y) {
          const cv::Vec2s* mv = m->flow.ptr<cv::Vec2s>(y);
          const std::uint8_t* r = m->reliable.ptr<std::uint8_t>(y);
          cv::Vec2f* dv = D.ptr<cv::Vec2f>(y);
          float* kv = key.ptr<float>(y);
          float* cv_ = conf.ptr<float>(y);
          for (int x = 0; x < fw; ++x) {
            const float mx = mv[x][0] / 16.0f, my = mv[x][1] / 16.0f;
            dv[x][0] += static_cast<float>(wj) * mx;
            dv[x][1] += static_cast<float>(wj) * my;
            // Nearer points move against the camera's motion (x) and with it downward (y).
            if (space_edge && o.collision == CollisionRule::kDisparity)
              kv[x] += static_cast<float>(wj * (-mx * d.x() + my * d.y()));
            if (!r[x]) cv_[x] *= 0.05f;
          }
        }
      }
      if (!any_space || o.collision == CollisionRule::kFastest) {
        for (int y = 0; y < fh; ++y) {
          const cv::Vec2f* dv = D.ptr<cv::Vec2f>(y);
          float* kv = key.ptr<float>(y);
          for (int x = 0; x < fw; ++x) kv[x] = std::hypot(dv[x][0], dv[x][1]);
        }
      }
      if (o.divergence_weights) {
        cv::Mat ch[2], gx, gy;
        cv::split(D, ch);
        cv::Sobel(ch[0], gx, CV_32F, 1, 0, 3, 1.0 / 8);
        cv::Sobel(ch[1], gy, CV_32F, 0, 1, 3, 1.0 / 8);
        cv::Mat div = gx + gy;
        for (int y = 0; y < fh; ++y) {
          const float* dv = div.ptr<float>(y);
          float* cv_ = conf.ptr<float>(y);
          for (int x = 0; x < fw; ++x) cv_[x] /= 1 + 4 * std::max(0.0f, dv[x]);
        }
      }
      // At the frames' resolution (a copy-free view when the fields are at it already).
      // The displacement upsampled smoothly; the depth key and the confidence are read at the
      // fields' resolution (nearest), which is all they need.
      cv::Mat Du = D;
      if (fw != W || fh != H) {
        cv::resize(D, Du, cv::Size(W, H), 0, 0, cv::INTER_LINEAR);
        cv::multiply(Du, cv::Scalar(sx, sy), Du);
      }
      std::vector<int> col_of(static_cast<std::size_t>(W));
      for (int x = 0; x < W; ++x)
        col_of[static_cast<std::size_t>(x)] = std::min(fw - 1, static_cast<int>(x / sx));
      // The colour correction is applied to each pixel as it is splatted.
      const cv::Mat& src = frames_(vi);
      std::array<float, 3> g{1, 1, 1}, off{0, 0, 0};
      if (o.colour_correction && colours_) {
        const ColourModel& cm =
            colours_->cameras.at(static_cast<std::size_t>(space_->frame(vi).camera));
        for (int c = 0; c < 3; ++c) {
          g[static_cast<std::size_t>(c)] = static_cast<float>(cm.gain[static_cast<std::size_t>(c)]);
          off[static_cast<std::size_t>(c)] =
              static_cast<float>(cm.offset[static_cast<std::size_t>(c)]);
        }
      }
      // Forward splat to the nearest pixel with the depth test, keeping for each target pixel
      // where in v_i its colour comes from: the winner's source position moved by the target's
      // offset from where the winner landed (the field taken as locally constant). Sampling v_i
      // there (bilinear, one remap) gives the warp sub-pixel accuracy without the cost of
      // splatting four ways.
      cv::Mat zbuf(H, W, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
      cv::Mat from(H, W, CV_32FC2, cv::Scalar(-1e4f, -1e4f));
      for (int y = 0; y < H; ++y) {
        const cv::Vec2f* dv = Du.ptr<cv::Vec2f>(y);
        const int fy = std::min(fh - 1, static_cast<int>(y / sy));
        const float* kv = key.ptr<float>(fy);
        const float* cf = conf.ptr<float>(fy);
        for (int x = 0; x < W; ++x) {
          const float px = static_cast<float>(x) + dv[x][0], py = static_cast<float>(y) + dv[x][1];
          const int tx = cvRound(px), ty = cvRound(py);
          if (tx < 0 || ty < 0 || tx >= W || ty >= H) continue;
          const int fx = col_of[static_cast<std::size_t>(x)];
          float& z = zbuf.ptr<float>(ty)[tx];
          if (kv[fx] <= z) continue;
          z = kv[fx];
          from.ptr<cv::Vec2f>(ty)[tx] =
              cv::Vec2f(static_cast<float>(x) + (static_cast<float>(tx) - px),
                        static_cast<float>(y) + (static_cast<float>(ty) - py));
          q.conf.ptr<float>(ty)[tx] = std::max(cf[fx], 1e-4f);
        }
      }
      // Cracks of a stretching warp: a hole takes its written neighbours' source positions
      // (moved by its offset from them) at half their confidence, two rings deep; only the holes
      // are visited.
      std::vector<int> holes;
      for (int y = 0; y < H; ++y) {
        const float* c = q.conf.ptr<float>(y);
        for (int x = 0; x < W; ++x)
          if (c[x] <= 0) holes.push_back(y * W + x);
      }
      struct Fill {
        int at;
        cv::Vec2f from;
        float conf;
      };
      std::vector<Fill> fills;
      for (int pass = 0; pass < 2 && !holes.empty(); ++pass) {
        fills.clear();
        std::vector<int> left;
        for (const int at : holes) {
          const int x = at % W, y = at / W;
          cv::Vec2f sum(0, 0);
          float cs = 0;
          int cnt = 0;
          for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy) {
            const float* c = q.conf.ptr<float>(yy);
            const cv::Vec2f* f = from.ptr<cv::Vec2f>(yy);
            for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx)
              if (c[xx] > 0) {
                sum += f[xx] + cv::Vec2f(static_cast<float>(x - xx), static_cast<float>(y - yy));
                cs += c[xx];
                ++cnt;
              }
          }
          if (cnt > 0) {
            fills.push_back(
                {at, sum / static_cast<float>(cnt), 0.5f * cs / static_cast<float>(cnt)});
          } else {
            left.push_back(at);
          }
        }
        for (const Fill& f : fills) {
          from.ptr<cv::Vec2f>(f.at / W)[f.at % W] = f.from;
          q.conf.ptr<float>(f.at / W)[f.at % W] = f.conf;
        }
        holes = std::move(left);
      }
      cv::remap(src, q.sampled, from, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      q.gain = g;
      q.offset = off;
    };
    std::vector<std::thread> pool;
    for (int i = 1; i < n; ++i) pool.emplace_back(warp, i);
    warp(0);
    for (std::thread& t : pool) t.join();
    // Eq. 5.2 with the confidences.
    acc = cv::Mat::zeros(H, W, CV_32FC3);
    cv::Mat wsum = cv::Mat::zeros(H, W, CV_32F);
    for (int y = 0; y < H; ++y) {
      cv::Vec3f* a = acc.ptr<cv::Vec3f>(y);
      float* ws = wsum.ptr<float>(y);
      for (int i = 0; i < n; ++i) {
        const float wi = static_cast<float>(out.where.weights[static_cast<std::size_t>(i)]);
        if (wi <= 0) continue;
        const Warped& q = warped[static_cast<std::size_t>(i)];
        const cv::Vec3b* r = q.sampled.ptr<cv::Vec3b>(y);
        const float* c = q.conf.ptr<float>(y);
        const float g0 = q.gain[0], g1 = q.gain[1], g2 = q.gain[2];
        const float o0 = q.offset[0], o1 = q.offset[1], o2 = q.offset[2];
        for (int x = 0; x < W; ++x) {
          if (c[x] <= 0) continue;
          const float w = wi * c[x];
          a[x][0] += w * (g0 * r[x][0] + o0);
          a[x][1] += w * (g1 * r[x][1] + o1);
          a[x][2] += w * (g2 * r[x][2] + o2);
          ws[x] += w;
        }
      }
    }
    long holes = 0;
    for (int y = 0; y < H; ++y) {
      cv::Vec3f* a = acc.ptr<cv::Vec3f>(y);
      const float* ws = wsum.ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        if (ws[x] > 0) {
          a[x] /= ws[x];
        } else {
          ++holes;
        }
      }
    }
    out.hole_fraction = static_cast<double>(holes) / (static_cast<double>(W) * H);
    // What no warped frame reached takes the simplex's frames blended where they stand.
    if (holes > 0) {
      cv::Mat fade = cv::Mat::zeros(H, W, CV_32FC3);
      for (int k = 0; k < n; ++k)
        if (out.where.weights[static_cast<std::size_t>(k)] > 0)
          cv::scaleAdd(Corrected(out.where.ids[static_cast<std::size_t>(k)], o.colour_correction),
                       out.where.weights[static_cast<std::size_t>(k)], fade, fade);
      fade.copyTo(acc, wsum == 0);
    }
  }
  if (o.method == Method::kSpacetime) acc = Shifted(acc, mean_pan);
  cv::Mat u8;
  acc(out.crop).convertTo(u8, CV_8UC3);
  out.rgb = u8;
  return out;
}

}  // namespace soi::spacetime
