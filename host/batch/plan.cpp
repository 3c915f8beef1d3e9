#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "process.hpp"
#include "soi/common/core/atomic_file.hpp"
#include "soi/common/dataset/reader.hpp"
#include "soi/common/digest/sha256.hpp"
#include "soi/host/batch/batch.hpp"

namespace soi::batch {

namespace fs = std::filesystem;

namespace {

Status WriteJson(const fs::path& path, const nlohmann::json& j) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  return WriteFileAtomically(path, j.dump(1) + "\n");
}

Result<nlohmann::json> ReadJson(const fs::path& path) {
  SOI_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(path));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return Corrupt(path.string() + ": not JSON");
  return j;
}

bool PlainWord(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  return true;
}

std::string HostName() {
  char buf[256] = {0};
  ::gethostname(buf, sizeof(buf) - 1);
  return buf;
}

// SOI_BATCH_FAULT="STAGE:INDEX:COUNT": does it hit this attempt of this task?
bool Injected(const Plan& plan, std::size_t stage, std::size_t task, int attempt) {
  const char* f = std::getenv("SOI_BATCH_FAULT");
  if (f == nullptr || *f == 0) return false;
  std::istringstream in(f);
  std::string name, index, count;
  if (!std::getline(in, name, ':') || !std::getline(in, index, ':') || !std::getline(in, count))
    return false;
  try {
    return name == plan.stages[stage].name && std::stoul(index) == task &&
           attempt <= std::stoi(count);
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

nlohmann::json PlanToJson(const Plan& plan) {
  nlohmann::json stages = nlohmann::json::array();
  for (const Stage& s : plan.stages) {
    nlohmann::json tasks = nlohmann::json::array();
    for (const Task& t : s.tasks) tasks.push_back({{"argv", t.argv}, {"outputs", t.outputs}});
    stages.push_back({{"name", s.name}, {"tasks", tasks}});
  }
  return {{"format", kPlanFormat},
          {"version", kPlanVersion},
          {"kind", plan.kind},
          {"results", plan.results},
          {"stages", stages}};
}

Status WritePlan(const fs::path& dir, const Plan& plan) {
  return WriteJson(dir / "plan.json", PlanToJson(plan));
}

Result<Plan> ReadPlan(const fs::path& dir) {
  SOI_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(dir / "plan.json"));
  return ParsePlan(text, (dir / "plan.json").string());
}

Result<Plan> ParsePlan(std::string_view text, const std::string& src) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return Corrupt(src + ": not JSON");
  if (!j.is_object() || !j.contains("format") || j["format"] != kPlanFormat)
    return Corrupt(src + ": format: expected \"" + std::string(kPlanFormat) + "\"");
  if (!j.contains("version") || j["version"] != kPlanVersion)
    return Unsupported(src + ": version: expected " + std::to_string(kPlanVersion));
  Plan p;
  if (j.contains("kind")) {
    if (!j["kind"].is_string()) return Corrupt(src + ": kind: expected a word");
    p.kind = j["kind"].get<std::string>();
  }
  auto strings = [&](const nlohmann::json& v, const std::string& where,
                     std::vector<std::string>* out) -> Status {
    if (!v.is_array()) return Corrupt(src + ": " + where + ": expected a list of strings");
    for (const auto& e : v) {
      if (!e.is_string()) return Corrupt(src + ": " + where + ": expected a list of strings");
      out->push_back(e.get<std::string>());
    }
    return Status::Ok();
  };
  if (j.contains("results")) SOI_RETURN_IF_ERROR(strings(j["results"], "results", &p.results));
  if (!j.contains("stages") || !j["stages"].is_array())
    return Corrupt(src + ": stages: expected a list");
  for (std::size_t s = 0; s < j["stages"].size(); ++s) {
    const nlohmann::json& js = j["stages"][s];
    const std::string where = "stages[" + std::to_string(s) + "]";
    Stage st;
    if (!js.is_object() || !js.contains("name") || !js["name"].is_string() ||
        !PlainWord(js["name"].get<std::string>()))
      return Corrupt(src + ": " + where + ".name: expected a plain word");
    st.name = js["name"];
    if (!js.contains("tasks") || !js["tasks"].is_array())
      return Corrupt(src + ": " + where + ".tasks: expected a list");
    for (std::size_t t = 0; t < js["tasks"].size(); ++t) {
      const std::string tw = where + ".tasks[" + std::to_string(t) + "]";
      const nlohmann::json& jt = js["tasks"][t];
      Task task;
      if (!jt.is_object() || !jt.contains("argv") || !jt.contains("outputs"))
        return Corrupt(src + ": " + tw + ": expected argv and outputs");
      SOI_RETURN_IF_ERROR(strings(jt["argv"], tw + ".argv", &task.argv));
      SOI_RETURN_IF_ERROR(strings(jt["outputs"], tw + ".outputs", &task.outputs));
      if (task.argv.empty()) return Corrupt(src + ": " + tw + ".argv: empty");
      st.tasks.push_back(std::move(task));
    }
    p.stages.push_back(std::move(st));
  }
  return p;
}

fs::path RecordPath(const fs::path& dir, const Plan& plan, std::size_t stage, std::size_t task) {
  return dir / "tasks" / plan.stages.at(stage).name / (std::to_string(task) + ".json");
}

fs::path LogPath(const fs::path& dir, const Plan& plan, std::size_t stage, std::size_t task) {
  return dir / "logs" / plan.stages.at(stage).name / (std::to_string(task) + ".log");
}

Result<TaskRecord> ReadRecord(const fs::path& dir, const Plan& plan, std::size_t stage,
                              std::size_t task) {
  const fs::path path = RecordPath(dir, plan, stage, task);
  std::error_code ec;
  if (!fs::exists(path, ec))
    return NotFound(path.string() + ": no record (the task has not ended)");
  SOI_ASSIGN_OR_RETURN(nlohmann::json j, ReadJson(path));
  TaskRecord r;
  if (!j.is_object() || !j.contains("exit_code") || !j["exit_code"].is_number_integer() ||
      !j.contains("outputs") || !j["outputs"].is_object())
    return Corrupt(path.string() + ": expected exit_code and outputs");
  try {  // a record written by another version, or damaged: named, never thrown
    r.attempt = j.value("attempt", 0);
    r.exit_code = j["exit_code"].get<int>();
    r.seconds = j.value("seconds", 0.0);
    r.host = j.value("host", "");
    r.error = j.value("error", "");
  } catch (const nlohmann::json::exception& e) {
    return Corrupt(path.string() + ": " + e.what());
  }
  for (const auto& [k, v] : j["outputs"].items()) {
    if (!v.is_string()) return Corrupt(path.string() + ": outputs." + k + ": expected a checksum");
    r.outputs[k] = v.get<std::string>();
  }
  return r;
}

bool TaskDone(const fs::path& dir, const Plan& plan, std::size_t stage, std::size_t task) {
  auto r = ReadRecord(dir, plan, stage, task);
  if (!r.ok() || r->exit_code != 0) return false;
  for (const std::string& out : plan.stages[stage].tasks[task].outputs) {
    const auto it = r->outputs.find(out);
    if (it == r->outputs.end()) return false;
    auto sum = Sha256File(out);
    if (!sum.ok() || *sum != it->second) return false;
  }
  return true;
}

Result<TaskRecord> RunTask(const fs::path& dir, const Plan& plan, std::size_t stage,
                           std::size_t task) {
  if (stage >= plan.stages.size() || task >= plan.stages[stage].tasks.size()) {
    return InvalidArgument("batch " + dir.string() + ": no task " + std::to_string(task) +
                           " in stage " + std::to_string(stage));
  }
  const Task& t = plan.stages[stage].tasks[task];
  TaskRecord r;
  auto previous = ReadRecord(dir, plan, stage, task);
  r.attempt = previous.ok() ? previous->attempt + 1 : 1;
  r.host = HostName();
  const fs::path log = LogPath(dir, plan, stage, task);
  std::error_code ec;
  fs::create_directories(log.parent_path(), ec);
  for (const std::string& out : t.outputs) fs::create_directories(fs::path(out).parent_path(), ec);
  {
    std::ofstream l(log, std::ios::app);
    l << "== attempt " << r.attempt << " on " << r.host << ":";
    for (const std::string& a : t.argv) l << " " << a;
    l << "\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (Injected(plan, stage, task, r.attempt)) {
    r.exit_code = 75;
    r.error = "injected fault (SOI_BATCH_FAULT)";
    std::ofstream(log, std::ios::app) << r.error << "\n";
  } else {
    auto code = detail::RunProcess(t.argv, log, nullptr);
    if (code.ok()) {
      r.exit_code = *code;
    } else {
      r.error = code.status().ToString();
      std::ofstream(log, std::ios::app) << r.error << "\n";
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.exit_code == 0) {
    for (const std::string& out : t.outputs) {
      auto sum = Sha256File(out);
      if (!sum.ok()) {
        r.exit_code = 70;  // the command said it succeeded without writing what it must
        r.error = "declared output missing: " + out;
        break;
      }
      r.outputs[out] = *sum;
    }
  }
  nlohmann::json outputs = nlohmann::json::object();
  for (const auto& [k, v] : r.outputs) outputs[k] = v;
  SOI_RETURN_IF_ERROR(WriteJson(RecordPath(dir, plan, stage, task), {{"attempt", r.attempt},
                                                                     {"exit_code", r.exit_code},
                                                                     {"seconds", r.seconds},
                                                                     {"host", r.host},
                                                                     {"error", r.error},
                                                                     {"outputs", outputs}}));
  return r;
}

Result<Plan> TrackPlan(const fs::path& dir, const std::vector<fs::path>& datasets,
                       std::size_t records_per_task, const std::string& soi, int threads) {
  if (records_per_task == 0) return InvalidArgument("records per task: expected at least 1");
  if (datasets.empty()) return InvalidArgument("track: expected at least one dataset");
  Plan p;
  p.kind = "track";
  Stage detect{"detect", {}}, merge{"merge", {}};
  const fs::path base = fs::absolute(dir);
  for (std::size_t d = 0; d < datasets.size(); ++d) {
    fs::path ds = fs::absolute(datasets[d]);
    if (fs::exists(ds / "dataset" / "metadata.json")) ds /= "dataset";
    auto reader = dataset::DatasetReader::Open(ds);
    if (!reader.ok()) return reader.status().WithContext("track plan");
    const std::size_t count = (*reader)->frame_count();
    const std::string name = std::to_string(d) + "-" + ds.parent_path().filename().string();
    std::vector<std::string> parts;
    for (std::size_t begin = 0; begin < count; begin += records_per_task) {
      const std::size_t end = std::min(count, begin + records_per_task);
      const std::string part =
          (base / "work" / "track" / name / (std::to_string(begin) + ".json")).string();
      detect.tasks.push_back({{soi, "track", ds.string(), "--records",
                               std::to_string(begin) + ":" + std::to_string(end), "--part", part,
                               "--threads", std::to_string(threads)},
                              {part}});
      parts.push_back(part);
    }
    const std::string out = (base / "out" / name / "detections-offline.json").string();
    const std::string html = (base / "out" / name / "detections-offline.html").string();
    std::vector<std::string> argv{soi, "track", ds.string(), "--from-parts"};
    argv.insert(argv.end(), parts.begin(), parts.end());
    argv.insert(argv.end(), {"-o", out});
    merge.tasks.push_back({argv, {out, html}});
    p.results.push_back(out);
  }
  p.stages = {detect, merge};
  return p;
}

Result<Plan> CompressPlan(const fs::path& dir, const fs::path& run,
                          const std::vector<std::string>& args, std::size_t groups,
                          std::size_t groups_per_task, const std::string& soi) {
  if (groups_per_task == 0) return InvalidArgument("groups per task: expected at least 1");
  if (groups == 0) return InvalidArgument("compress: the tree has no reference group");
  Plan p;
  p.kind = "compress";
  const fs::path base = fs::absolute(dir);
  const std::string out = (base / "out" / "sea.soi").string();
  std::vector<std::string> head{soi, "compress", fs::absolute(run).string()};
  head.insert(head.end(), args.begin(), args.end());
  Stage encode{"encode", {}}, assemble{"assemble", {}};
  std::vector<std::string> parts;
  for (std::size_t begin = 0; begin < groups; begin += groups_per_task) {
    const std::size_t end = std::min(groups, begin + groups_per_task);
    const std::string part =
        (base / "work" / "compress" / (std::to_string(begin) + ".part")).string();
    std::vector<std::string> argv = head;
    argv.insert(argv.end(), {"--groups", std::to_string(begin) + ":" + std::to_string(end),
                             "--part", part, "-o", out});
    encode.tasks.push_back({argv, {part}});
    parts.push_back(part);
  }
  std::vector<std::string> argv = head;
  argv.push_back("--from-parts");
  argv.insert(argv.end(), parts.begin(), parts.end());
  argv.insert(argv.end(), {"-o", out});
  assemble.tasks.push_back({argv, {out}});
  p.stages = {encode, assemble};
  p.results = {out};
  return p;
}

}  // namespace soi::batch
