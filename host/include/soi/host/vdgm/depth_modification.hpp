// View-dependent geometry modification (ar-vdgm-vdtm, Section 4): the rough model's depth map
// at the user's camera, its target region expanded and its depths smoothed by the discrete
// Poisson equation of Eq. (1), with the pairs across jump edges (Eq. 2) left out so that
// self-occlusions stay sharp.
//
//   min over d_j, j in Omega_E:  sum_{j in Omega_U} (d_j - dbar_j)^2
//                              + lambda sum_{(j,i) in A_U} (d_j - d_i)^2
//
// Omega_U is the region the rough mesh covers (its depths dbar), Omega_E that region dilated
// `expand_px` times (the paper's erosion of the background), A_U the 4-neighbour pairs inside
// Omega_E without those whose two original depths differ by more than theta_JE. The normal
// equations (D + lambda L) d = D dbar are symmetric positive definite on every connected part
// that holds a data pixel; a part without one (a target region given by the caller that the
// mesh does not reach) has no solution and is left out and counted, never solved.
//
// Solvers (the issue asks for the residual against iterations and time of each):
//  - kCg, kJacobiCg: conjugate gradient on the masked 5-point stencil applied in place (no
//    matrix is assembled: per frame that would cost more than the solve), plain or with the
//    diagonal as preconditioner;
//  - kIcCg: CG preconditioned with Eigen's incomplete Cholesky of the assembled matrix;
//  - kMultigridCg: CG preconditioned with one symmetric V(2,2)-cycle: 2 x 2 aggregation, each
//    coarse operator the Galerkin product P^T A P of piecewise-constant prolongation (again a
//    data diagonal plus a weighted 4-neighbour Laplacian), damped Jacobi, the coarsest level
//    solved densely;
//  - kEigenCg: Eigen::ConjugateGradient on the assembled matrix (the library's own, the peer
//    baseline).
// The CG loop is written here (for the hand-rolled operators) because Eigen's solver reports no
// per-iteration residual; the preconditioners and the reference come from Eigen.
//
// Warm start: a DepthModifier keeps its last solution; with `warm_start` each unknown starts
// from it where the previous frame had a depth at that pixel (a moving user camera changes the
// region little from frame to frame), otherwise from its data value or, in the expanded ring,
// the mean of its already-started neighbours (grown ring by ring).
//
// Thread-safety: a DepthModifier is used by one thread at a time; distinct ones are independent.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::vdgm {

// A depth map: width x height floats, row-major; a value that is not finite or <= 0 is "no
// surface".
struct DepthMap {
  int width = 0;
  int height = 0;
  std::vector<float> depth;
  bool Has(int x, int y) const;
};

enum class Solver { kCg, kJacobiCg, kIcCg, kMultigridCg, kEigenCg };
const char* SolverName(Solver s);
// "cg", "jacobi", "ic", "multigrid", "eigen"; kInvalidArgument naming the choices otherwise.
Result<Solver> ParseSolver(const std::string& name);

struct ModifyOptions {
  int expand_px = 4;        // dilations (3 x 3) of the mesh's region into Omega_E; 0: none
  double jump_edge = 0.05;  // theta_JE, in depth units; infinity: no pair is cut
  double smoothness = 1.0;  // lambda (the paper's 1)
  Solver solver = Solver::kMultigridCg;
  double tolerance = 1e-6;  // on the relative residual |b - A d| / |b|
  int max_iterations = 5000;
  bool warm_start = true;
  bool record_history = false;  // the residual after every iteration, with its time
  Status Validate() const;      // kInvalidArgument naming the field
};

struct ResidualSample {
  int iteration = 0;
  double relative_residual = 0;
  double time_ms = 0;  // since the solve started
};

struct ModifyStats {
  int data_pixels = 0;      // |Omega_U|
  int expanded_pixels = 0;  // |Omega_E \ Omega_U|
  int unknowns = 0;         // solved (Omega_E less the parts without data)
  int dropped_pixels = 0;   // in parts of Omega_E no data pixel reaches
  long long pairs = 0;      // |A_U|
  long long jump_pairs_cut = 0;
  int iterations = 0;
  double relative_residual = 0;
  bool converged = false;
  bool warm_started = false;
  double setup_ms = 0;  // regions, pairs, ordering (and the matrix, for the assembled solvers)
  double solve_ms = 0;
  std::vector<ResidualSample> history;
  std::string solver;
};

class DepthModifier {
 public:
  // `mesh_depth`: the rough model's depth at the user camera (Omega_U where it has a surface).
  // `target` (optional, width x height, nonzero = in Omega_E): the region to fill instead of
  // the dilated mesh region (it is joined with Omega_U). The result has the modified depth on
  // every solved pixel and "no surface" (0) elsewhere. kInvalidArgument for bad options or a
  // target of the wrong size; a solve that stops at max_iterations is not an error (stats say
  // converged false and the residual reached).
  Status Modify(const DepthMap& mesh_depth, const ModifyOptions& options, DepthMap* out,
                ModifyStats* stats, const std::vector<std::uint8_t>* target = nullptr);
  // Forget the previous solution (the next frame starts cold).
  void Reset() { previous_ = {}; }

 private:
  DepthMap previous_;
};

}  // namespace soi::vdgm
