// The zigzag plan as the cart keeps it on disk (plan.json beside a run's progress): JSON with
// a format version, written atomically, and the hash that ties a progress file to its plan.
// The planner itself is common's (soi/common/coverage/zigzag_planner.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "soi/common/core/status.hpp"
#include "soi/common/coverage/zigzag_planner.hpp"

namespace soi::cart::motion {

using geom::Vec2d;
using scene::Polygon2;

inline constexpr int kZigzagPlanFormatVersion = 1;

// A hash of what the cart drives (rows, transitions, region, spacing): progress files carry
// it so a progress file made for another plan is refused.
std::uint64_t PlanHash(const coverage::ZigzagPlan& plan);
std::string PlanHashHex(const coverage::ZigzagPlan& plan);

// JSON (format_version 1). Parse errors name `name`, the byte or the field and what was wanted.
std::string PlanToJson(const coverage::ZigzagPlan& plan);
Result<coverage::ZigzagPlan> PlanFromJson(std::string_view text,
                                          const std::string& name = "<memory>");
// Written atomically (temporary file, fsync, rename).
Status SavePlan(const std::filesystem::path& path, const coverage::ZigzagPlan& plan);
Result<coverage::ZigzagPlan> LoadPlan(const std::filesystem::path& path);

}  // namespace soi::cart::motion
