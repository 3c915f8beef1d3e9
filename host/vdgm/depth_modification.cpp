#include "soi/host/vdgm/depth_modification.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/Sparse>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>

namespace soi::vdgm {

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr int kDx[4] = {1, -1, 0, 0};
constexpr int kDy[4] = {0, 0, 1, -1};

// One grid level of the system: each unknown has a data weight and up to four weighted links
// (right, left, down, up), so A x = (data + sum w) x_k - sum w x_neighbour.
struct Level {
  int w = 0, h = 0;
  std::vector<int> idx;  // pixel -> unknown, -1 outside
  std::vector<int> px;   // unknown -> pixel
  std::vector<double> data;
  std::vector<std::array<int, 4>> nb;
  std::vector<std::array<double, 4>> nw;
  std::vector<double> diag;
  std::vector<int> parent;  // unknown -> unknown of the next coarser level
  int size() const { return static_cast<int>(px.size()); }

  // Absent links point at the unknown itself with weight 0, so the loop has no branch.
  void Apply(const std::vector<double>& x, std::vector<double>* y) const {
    const int n = size();
    y->resize(n);
    const double* xv = x.data();
    double* yv = y->data();
    for (int k = 0; k < n; ++k) {
      const auto& b = nb[k];
      const auto& c = nw[k];
      yv[k] = diag[k] * xv[k] - (c[0] * xv[b[0]] + c[1] * xv[b[1]]) -
              (c[2] * xv[b[2]] + c[3] * xv[b[3]]);
    }
  }
  void FinishDiagonal() {
    diag.assign(data.begin(), data.end());
    for (int k = 0; k < size(); ++k)
      for (int d = 0; d < 4; ++d) diag[k] += nw[k][d];
  }
};

// Aggregates 2 x 2 blocks: the Galerkin operator P^T A P of piecewise-constant prolongation,
// which is again a data diagonal plus a weighted 4-neighbour graph Laplacian (links inside a
// block cancel, links across blocks add up).
Level Coarsen(Level* fine) {
  Level c;
  c.w = (fine->w + 1) / 2;
  c.h = (fine->h + 1) / 2;
  c.idx.assign(static_cast<std::size_t>(c.w) * static_cast<std::size_t>(c.h), -1);
  fine->parent.assign(static_cast<std::size_t>(fine->size()), -1);
  for (int k = 0; k < fine->size(); ++k) {
    const int p = fine->px[k];
    const int cp = (p / fine->w / 2) * c.w + (p % fine->w) / 2;
    int& ci = c.idx[cp];
    if (ci < 0) {
      ci = c.size();
      c.px.push_back(cp);
      c.data.push_back(0);
      c.nb.push_back({ci, ci, ci, ci});
      c.nw.push_back({0, 0, 0, 0});
    }
    fine->parent[k] = ci;
    c.data[ci] += fine->data[k];
  }
  for (int k = 0; k < fine->size(); ++k) {
    const int ci = fine->parent[k];
    for (int d = 0; d < 4; ++d) {
      const int m = fine->nb[k][d];
      const int cm = fine->parent[m];
      if (cm == ci) continue;
      // The blocks of a 4-neighbour link are 4-neighbours in the same direction.
      c.nb[ci][d] = cm;
      c.nw[ci][d] += fine->nw[k][d];
    }
  }
  c.FinishDiagonal();
  return c;
}

// The multigrid hierarchy and one symmetric V(2,2)-cycle with damped Jacobi, the coarsest level
// solved densely: a symmetric positive definite preconditioner for CG.
class Multigrid {
 public:
  explicit Multigrid(const Level& finest) {
    levels_.push_back(finest);
    while (levels_.back().size() > kCoarsest && levels_.back().w > 2 && levels_.back().h > 2) {
      Level next = Coarsen(&levels_.back());
      levels_.push_back(std::move(next));
    }
    const Level& c = levels_.back();
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(c.size(), c.size());
    for (int k = 0; k < c.size(); ++k) {
      a(k, k) = c.diag[k];
      for (int d = 0; d < 4; ++d) {
        a(k, c.nb[k][d]) -= c.nw[k][d];
      }
    }
    coarse_.compute(a);
    work_.resize(levels_.size());
  }
  int levels() const { return static_cast<int>(levels_.size()); }

  void Apply(const std::vector<double>& r, std::vector<double>* z) { Cycle(0, r, z); }

 private:
  static constexpr int kCoarsest = 256;
  static constexpr int kSweeps = 2;
  static constexpr double kOmega = 0.7;
  struct Work {
    std::vector<double> ax, res, bc, xc;
  };

  void Smooth(const Level& l, const std::vector<double>& b, std::vector<double>* x, Work* w) {
    for (int s = 0; s < kSweeps; ++s) {
      l.Apply(*x, &w->ax);
      for (int k = 0; k < l.size(); ++k) (*x)[k] += kOmega * (b[k] - w->ax[k]) / l.diag[k];
    }
  }

  void Cycle(std::size_t li, const std::vector<double>& b, std::vector<double>* x) {
    const Level& l = levels_[li];
    x->assign(static_cast<std::size_t>(l.size()), 0.0);
    if (li + 1 == levels_.size()) {
      Eigen::Map<const Eigen::VectorXd> bv(b.data(), l.size());
      Eigen::Map<Eigen::VectorXd>(x->data(), l.size()) = coarse_.solve(bv);
      return;
    }
    Work& w = work_[li];
    Smooth(l, b, x, &w);
    l.Apply(*x, &w.ax);
    const Level& c = levels_[li + 1];
    w.bc.assign(static_cast<std::size_t>(c.size()), 0.0);
    for (int k = 0; k < l.size(); ++k) w.bc[l.parent[k]] += b[k] - w.ax[k];
    Cycle(li + 1, w.bc, &w.xc);
    for (int k = 0; k < l.size(); ++k) (*x)[k] += w.xc[l.parent[k]];
    Smooth(l, b, x, &w);
  }

  std::vector<Level> levels_;
  std::vector<Work> work_;
  Eigen::LLT<Eigen::MatrixXd> coarse_;
};

Eigen::SparseMatrix<double> Assemble(const Level& l) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(l.size()) * 5);
  for (int k = 0; k < l.size(); ++k) {
    t.emplace_back(k, k, l.diag[k]);
    for (int d = 0; d < 4; ++d) {
      if (l.nw[k][d] != 0) t.emplace_back(k, l.nb[k][d], -l.nw[k][d]);
    }
  }
  Eigen::SparseMatrix<double> a(l.size(), l.size());
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace

bool DepthMap::Has(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) return false;
  const float d = depth[static_cast<std::size_t>(y) * width + x];
  return std::isfinite(d) && d > 0;
}

const char* SolverName(Solver s) {
  switch (s) {
    case Solver::kCg: return "cg";
    case Solver::kJacobiCg: return "jacobi";
    case Solver::kIcCg: return "ic";
    case Solver::kMultigridCg: return "multigrid";
    case Solver::kEigenCg: return "eigen";
  }
  return "?";
}

Result<Solver> ParseSolver(const std::string& name) {
  for (Solver s :
       {Solver::kCg, Solver::kJacobiCg, Solver::kIcCg, Solver::kMultigridCg, Solver::kEigenCg})
    if (name == SolverName(s)) return s;
  return InvalidArgument("solver: " + name + ": expected cg, jacobi, ic, multigrid or eigen");
}

Status ModifyOptions::Validate() const {
  if (expand_px < 0 || expand_px > 1000)
    return InvalidArgument("expand_px: " + std::to_string(expand_px) + " (expected 0..1000)");
  if (!(jump_edge >= 0)) return InvalidArgument("jump_edge: expected >= 0 (infinity: no cut)");
  if (!(smoothness > 0) || !std::isfinite(smoothness))
    return InvalidArgument("smoothness: expected a positive finite weight");
  if (!(tolerance > 0 && tolerance < 1)) return InvalidArgument("tolerance: expected in (0, 1)");
  if (max_iterations < 1) return InvalidArgument("max_iterations: expected >= 1");
  return Status::Ok();
}

Status DepthModifier::Modify(const DepthMap& in, const ModifyOptions& o, DepthMap* out,
                             ModifyStats* stats, const std::vector<std::uint8_t>* target) {
  SOI_RETURN_IF_ERROR(o.Validate());
  const int w = in.width, h = in.height;
  const std::size_t n_px =
      static_cast<std::size_t>(std::max(w, 0)) * static_cast<std::size_t>(std::max(h, 0));
  if (w <= 0 || h <= 0 || in.depth.size() != n_px) {
    return InvalidArgument(fmt::format("depth map: {}x{} with {} values", w, h, in.depth.size()));
  }
  if (target && target->size() != n_px) {
    return InvalidArgument(
        fmt::format("target region: {} values, expected {} ({}x{})", target->size(), n_px, w, h));
  }
  const Clock::time_point t_setup = Clock::now();
  *stats = {};
  stats->solver = SolverName(o.solver);
  // Omega_U and Omega_E.
  std::vector<std::uint8_t> data(n_px, 0), region(n_px, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) data[y * w + x] = in.Has(x, y) ? 1 : 0;
  if (target) {
    for (std::size_t p = 0; p < n_px; ++p) region[p] = ((*target)[p] != 0 || data[p]) ? 1 : 0;
  } else {
    region = data;
    if (o.expand_px > 0) {  // the 3 x 3 dilation, expand_px times (OpenCV's, vectorized)
      cv::Mat m(h, w, CV_8UC1, region.data());
      cv::dilate(m, m, cv::Mat::ones(3, 3, CV_8UC1), cv::Point(-1, -1), o.expand_px,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
    }
  }
  // A_U, and the parts a data pixel reaches (breadth-first from every data pixel).
  auto depth_at = [&](std::size_t p) { return static_cast<double>(in.depth[p]); };
  auto linked = [&](std::size_t p, std::size_t q) {
    if (!region[p] || !region[q]) return false;
    if (data[p] && data[q] && std::abs(depth_at(p) - depth_at(q)) > o.jump_edge) return false;
    return true;
  };
  // fn(direction, neighbour pixel) for each 4-neighbour of pixel p inside the image.
  auto for_each_neighbour = [w, h](std::size_t p, auto&& fn) {
    const int x = static_cast<int>(p % static_cast<std::size_t>(w)),
              y = static_cast<int>(p / static_cast<std::size_t>(w));
    for (int d = 0; d < 4; ++d) {
      const int xx = x + kDx[d], yy = y + kDy[d];
      if (xx >= 0 && yy >= 0 && xx < w && yy < h) fn(d, static_cast<std::size_t>(yy * w + xx));
    }
  };
  std::vector<std::uint8_t> reached(n_px, 0);
  std::deque<std::size_t> queue;
  for (std::size_t p = 0; p < n_px; ++p) {
    if (data[p]) {
      reached[p] = 1;
      queue.push_back(p);
    }
  }
  while (!queue.empty()) {
    const std::size_t p = queue.front();
    queue.pop_front();
    for_each_neighbour(p, [&](int, std::size_t q) {
      if (!reached[q] && linked(p, q)) {
        reached[q] = 1;
        queue.push_back(q);
      }
    });
  }
  Level l0;
  l0.w = w;
  l0.h = h;
  l0.idx.assign(n_px, -1);
  for (std::size_t p = 0; p < n_px; ++p) {
    if (!region[p]) continue;
    if (data[p])
      ++stats->data_pixels;
    else
      ++stats->expanded_pixels;
    if (!reached[p]) {
      ++stats->dropped_pixels;
      continue;
    }
    l0.idx[p] = l0.size();
    l0.px.push_back(static_cast<int>(p));
    l0.data.push_back(data[p] ? 1.0 : 0.0);
  }
  const int n = l0.size();
  stats->unknowns = n;
  l0.nb.resize(n);
  for (int k = 0; k < n; ++k) l0.nb[k] = {k, k, k, k};
  l0.nw.assign(n, {0, 0, 0, 0});
  std::vector<double> b(static_cast<std::size_t>(n), 0.0);
  for (int k = 0; k < n; ++k) {
    const std::size_t p = static_cast<std::size_t>(l0.px[k]);
    if (data[p]) b[k] = depth_at(p);
    for_each_neighbour(p, [&](int d, std::size_t q) {
      if (!region[q]) return;
      if (!linked(p, q)) {
        if (d == 0 || d == 2) ++stats->jump_pairs_cut;  // each pair once
        return;
      }
      if (l0.idx[q] < 0) return;
      l0.nb[k][d] = l0.idx[q];
      l0.nw[k][d] = o.smoothness;
      if (d == 0 || d == 2) ++stats->pairs;
    });
  }
  l0.FinishDiagonal();

  // The start: the previous frame's depth, the data, the ring grown from its neighbours.
  std::vector<double> x(static_cast<std::size_t>(n), 0.0);
  std::vector<std::uint8_t> started(static_cast<std::size_t>(n), 0);
  const bool warm = o.warm_start && previous_.width == w && previous_.height == h;
  for (int k = 0; k < n; ++k) {
    const std::size_t p = static_cast<std::size_t>(l0.px[k]);
    const float prev = warm ? previous_.depth[p] : 0.0f;
    if (warm && std::isfinite(prev) && prev > 0) {
      x[k] = prev;
      started[k] = 1;
      stats->warm_started = true;
    } else if (data[p]) {
      x[k] = depth_at(p);
      started[k] = 1;
    }
  }
  for (bool grew = true; grew;) {
    grew = false;
    std::vector<int> ring;
    for (int k = 0; k < n; ++k) {
      if (started[k]) continue;
      double s = 0;
      int c = 0;
      for (int d = 0; d < 4; ++d)
        if (const int m = l0.nb[k][d]; l0.nw[k][d] != 0 && started[m]) {
          s += x[m];
          ++c;
        }
      if (c > 0) {
        x[k] = s / c;
        ring.push_back(k);
      }
    }
    for (int k : ring) started[k] = 1;
    grew = !ring.empty();
  }

  std::unique_ptr<Multigrid> mg;
  std::unique_ptr<Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>>> ic;
  Eigen::SparseMatrix<double> a;
  if (n > 0 && o.solver == Solver::kMultigridCg) mg = std::make_unique<Multigrid>(l0);
  if (n > 0 && (o.solver == Solver::kIcCg || o.solver == Solver::kEigenCg)) a = Assemble(l0);
  if (n > 0 && o.solver == Solver::kIcCg) {
    ic = std::make_unique<
        Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>>>();
    ic->compute(a);
    if (ic->info() != Eigen::Success)
      return Internal("incomplete Cholesky failed on the VDGM system");
  }
  stats->setup_ms = MsSince(t_setup);

  const Clock::time_point t_solve = Clock::now();
  const double b_norm = std::sqrt(Dot(b, b));
  if (n == 0 || b_norm == 0) {
    stats->converged = true;
  } else if (o.solver == Solver::kEigenCg) {
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    cg.setTolerance(o.tolerance);
    cg.setMaxIterations(o.max_iterations);
    cg.compute(a);
    Eigen::Map<const Eigen::VectorXd> bv(b.data(), n);
    Eigen::Map<Eigen::VectorXd> xv(x.data(), n);
    xv = cg.solveWithGuess(bv, Eigen::VectorXd(xv));
    stats->iterations = static_cast<int>(cg.iterations());
    stats->relative_residual = cg.error();
    stats->converged = cg.info() == Eigen::Success;
    if (o.record_history)
      stats->history.push_back({stats->iterations, stats->relative_residual, MsSince(t_solve)});
  } else {
    // Preconditioned conjugate gradient (Saad, Iterative Methods, Alg. 9.1).
    std::vector<double> r(static_cast<std::size_t>(n)), z(static_cast<std::size_t>(n)), p, ap;
    l0.Apply(x, &ap);
    for (int k = 0; k < n; ++k) r[k] = b[k] - ap[k];
    auto precondition = [&](const std::vector<double>& in_r, std::vector<double>* out_z) {
      switch (o.solver) {
        case Solver::kCg: *out_z = in_r; break;
        case Solver::kJacobiCg:
          out_z->resize(in_r.size());
          for (int k = 0; k < n; ++k) (*out_z)[k] = in_r[k] / l0.diag[k];
          break;
        case Solver::kIcCg: {
          Eigen::Map<const Eigen::VectorXd> rv(in_r.data(), n);
          out_z->resize(in_r.size());
          Eigen::Map<Eigen::VectorXd>(out_z->data(), n) = ic->solve(rv);
          break;
        }
        case Solver::kMultigridCg: mg->Apply(in_r, out_z); break;
        case Solver::kEigenCg: break;
      }
    };
    double res = std::sqrt(Dot(r, r)) / b_norm;
    if (o.record_history) stats->history.push_back({0, res, MsSince(t_solve)});
    int it = 0;
    if (res > o.tolerance) {
      precondition(r, &z);
      p = z;
      double rz = Dot(r, z);
      for (it = 1; it <= o.max_iterations; ++it) {
        l0.Apply(p, &ap);
        const double pap = Dot(p, ap);
        if (!(pap > 0)) break;  // breakdown: A is SPD on what is solved, so only at convergence
        const double alpha = rz / pap;
        for (int k = 0; k < n; ++k) {
          x[k] += alpha * p[k];
          r[k] -= alpha * ap[k];
        }
        res = std::sqrt(Dot(r, r)) / b_norm;
        if (o.record_history) stats->history.push_back({it, res, MsSince(t_solve)});
        if (res <= o.tolerance) break;
        precondition(r, &z);
        const double rz_next = Dot(r, z);
        const double beta = rz_next / rz;
        rz = rz_next;
        for (int k = 0; k < n; ++k) p[k] = z[k] + beta * p[k];
      }
    }
    stats->iterations = std::min(it, o.max_iterations);
    stats->relative_residual = res;
    stats->converged = res <= o.tolerance;
  }
  stats->solve_ms = MsSince(t_solve);

  out->width = w;
  out->height = h;
  out->depth.assign(n_px, 0.0f);
  for (int k = 0; k < n; ++k) out->depth[l0.px[k]] = static_cast<float>(x[k]);
  previous_ = *out;
  return Status::Ok();
}

}  // namespace soi::vdgm
