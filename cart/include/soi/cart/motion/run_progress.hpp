// RunProgress: which rows of a zigzag plan are covered, and where along the current row the
// cart is, so a run resumes after a stop or a daemon restart from the last covered row. Saved
// atomically (temporary file, fsync, rename) as small JSON; a file made for another plan is
// refused by the plan hash.
//
// A plain value type, not synchronised: the run's control thread owns it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"

namespace soi::cart::motion {

inline constexpr int kRunProgressFormatVersion = 1;

class RunProgress {
 public:
  explicit RunProgress(const coverage::ZigzagPlan& plan);

  const std::string& plan_hash() const { return plan_hash_; }
  int row_count() const { return static_cast<int>(covered_.size()); }
  bool covered(int row) const;
  int covered_count() const;
  bool complete() const { return covered_count() == row_count(); }
  // The first row not covered yet, or -1 when the run is complete.
  int FirstUncovered() const;
  // Where the cart was last seen on a row (-1: not on a row) and how far along it, metres.
  int current_row() const { return current_row_; }
  double along() const { return along_; }

  // kInvalidArgument for a row outside the plan.
  Status MarkCovered(int row);
  Status SetPosition(int row, double along);

  std::string ToJson() const;
  // Refuses (kFailedPrecondition) a progress file whose plan hash or row count differs from
  // `plan`'s, naming both hashes; kParseError naming `name` and the field for bad content.
  static Result<RunProgress> FromJson(std::string_view text, const std::string& name,
                                      const coverage::ZigzagPlan& plan);
  Status Save(const std::filesystem::path& path) const;
  static Result<RunProgress> Load(const std::filesystem::path& path,
                                  const coverage::ZigzagPlan& plan);

 private:
  std::string plan_hash_;
  std::vector<bool> covered_;
  int current_row_ = -1;
  double along_ = 0;
};

}  // namespace soi::cart::motion
