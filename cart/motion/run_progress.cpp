#include "soi/cart/motion/run_progress.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "json_fields.hpp"
#include "soi/cart/motion/plan_io.hpp"
#include "soi/common/core/atomic_file.hpp"

namespace soi::cart::motion {

using namespace json_fields;  // NOLINT(google-build-using-namespace)

RunProgress::RunProgress(const coverage::ZigzagPlan& plan)
    : plan_hash_(PlanHashHex(plan)), covered_(plan.rows.size(), false) {}

bool RunProgress::covered(int row) const {
  return row >= 0 && row < row_count() && covered_[static_cast<std::size_t>(row)];
}

int RunProgress::covered_count() const {
  return static_cast<int>(std::count(covered_.begin(), covered_.end(), true));
}

int RunProgress::FirstUncovered() const {
  for (int r = 0; r < row_count(); ++r) {
    if (!covered_[static_cast<std::size_t>(r)]) return r;
  }
  return -1;
}

Status RunProgress::MarkCovered(int row) {
  if (row < 0 || row >= row_count()) {
    return InvalidArgument(
        fmt::format("run progress: row {} is not in the plan (0..{})", row, row_count() - 1));
  }
  covered_[static_cast<std::size_t>(row)] = true;
  if (current_row_ == row) {
    current_row_ = -1;
    along_ = 0;
  }
  return Status::Ok();
}

Status RunProgress::SetPosition(int row, double along) {
  if (row < -1 || row >= row_count()) {
    return InvalidArgument(
        fmt::format("run progress: row {} is not in the plan (-1..{})", row, row_count() - 1));
  }
  if (!std::isfinite(along) || along < 0) {
    return InvalidArgument(
        fmt::format("run progress: along = {} must be a finite distance >= 0", along));
  }
  current_row_ = row;
  along_ = row >= 0 ? along : 0;
  return Status::Ok();
}

std::string RunProgress::ToJson() const {
  // Covered rows as [first, last] ranges: a run covers rows in order, so this stays tiny.
  Json ranges = Json::array();
  for (int r = 0; r < row_count();) {
    if (!covered_[static_cast<std::size_t>(r)]) {
      ++r;
      continue;
    }
    int e = r;
    while (e + 1 < row_count() && covered_[static_cast<std::size_t>(e + 1)]) ++e;
    ranges.push_back(Json::array({r, e}));
    r = e + 1;
  }
  Json j = {{"format_version", kRunProgressFormatVersion},
            {"kind", "soi.run_progress"},
            {"plan_hash", plan_hash_},
            {"rows", row_count()},
            {"covered", ranges},
            {"current_row", current_row_},
            {"along", along_}};
  return j.dump();
}

Result<RunProgress> RunProgress::FromJson(std::string_view text, const std::string& name,
                                          const coverage::ZigzagPlan& plan) {
  const Json j = Json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return ParseError(name + ": not JSON");
  try {
    const long long version = Integer(j, "", "format_version", 0, 1 << 30);
    if (version != kRunProgressFormatVersion) {
      return Unsupported(
          fmt::format("{}: progress format_version {} is not supported (this build reads {})", name,
                      version, kRunProgressFormatVersion));
    }
    if (String(j, "", "kind") != "soi.run_progress")
      throw FieldError("kind: expected \"soi.run_progress\"");
    RunProgress p(plan);
    const std::string hash = String(j, "", "plan_hash");
    const long long rows = Integer(j, "", "rows", 0, 1 << 30);
    if (hash != p.plan_hash_ || rows != p.row_count()) {
      return FailedPrecondition(
          fmt::format("{}: progress belongs to plan {} ({} rows) but the current plan is {} ({} "
                      "rows): the plan "
                      "changed since this run started; start a new run (or restore the old plan)",
                      name, hash, rows, p.plan_hash_, p.row_count()));
    }
    const Json& ranges = Array(j, "", "covered");
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const std::string path = fmt::format("covered[{}]", i);
      const Json& r = ranges[i];
      if (!r.is_array() || r.size() != 2 || !r[0].is_number_integer() ||
          !r[1].is_number_integer()) {
        throw FieldError(path + ": expected [first, last] row indices");
      }
      const long long a = r[0].get<long long>(), b = r[1].get<long long>();
      if (a < 0 || b < a || b >= rows) {
        throw FieldError(
            fmt::format("{}: [{}, {}] is not a row range within 0..{}", path, a, b, rows - 1));
      }
      for (long long k = a; k <= b; ++k) p.covered_[static_cast<std::size_t>(k)] = true;
    }
    p.current_row_ = static_cast<int>(Integer(j, "", "current_row", -1, rows - 1));
    p.along_ = Number(j, "", "along");
    if (!(p.along_ >= 0)) throw FieldError("along: expected a distance >= 0");
    return p;
  } catch (const FieldError& e) {
    return ParseError(fmt::format("{}: {}", name, e.what()));
  } catch (const nlohmann::json::exception& e) {
    return ParseError(fmt::format("{}: {}", name, e.what()));
  }
}

Status RunProgress::Save(const std::filesystem::path& path) const {
  return WriteFileAtomically(path, ToJson());
}

Result<RunProgress> RunProgress::Load(const std::filesystem::path& path,
                                      const coverage::ZigzagPlan& plan) {
  SOI_ASSIGN_OR_RETURN(std::string text, ReadWholeFile(path));
  return FromJson(text, path.string(), plan);
}

}  // namespace soi::cart::motion
