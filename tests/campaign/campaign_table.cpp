// campaign_table: the fault campaign's cells (one JSON file each, written by fault_campaign_tests)
// as the markdown table of docs/safety.md: a row per fault, a column per phase, each cell the
// verdict, the time to a safe state and what the daemon said.
//   campaign_table DIR            print the table
//   campaign_table DIR --doc FILE replace the text between the campaign markers in FILE
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

constexpr const char* kBegin = "<!-- fault-campaign:begin -->";
constexpr const char* kEnd = "<!-- fault-campaign:end -->";

std::string Short(const std::string& state, const char* prefix) {
  return state.rfind(prefix, 0) == 0 ? state.substr(std::string(prefix).size()) : state;
}

std::string CellText(const nlohmann::json& c) {
  std::ostringstream s;
  s << (c.value("passed", false) ? "ok" : "**FAIL**");
  const double safe = c.value("time_to_safe_s", -1.0);
  if (safe > 0) s << " " << std::fixed << std::setprecision(2) << safe << " s";
  if (c.contains("safety")) {
    std::string st = Short(c["safety"].get<std::string>(), "SAFETY_STATE_");
    std::transform(st.begin(), st.end(), st.begin(),
                   [](unsigned char ch) { return std::tolower(ch); });
    s << ", " << st;
  }
  if (c.contains("run")) {
    std::string r = Short(c["run"].get<std::string>(), "RUN_STATE_");
    std::transform(r.begin(), r.end(), r.begin(),
                   [](unsigned char ch) { return std::tolower(ch); });
    if (r != "idle") s << ", run " << r;
  }
  if (c.contains("started") && !c["started"].get<bool>()) s << ", did not start";
  if (c.value("exit", 0) > 0) s << ", exit " << c["exit"].get<int>();
  if (c.value("frames_lost", 0) > 0) s << ", " << c["frames_lost"].get<int>() << " frames lost";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::cerr << "usage: campaign_table DIR [--doc FILE]\n";
    return argc < 2 ? 2 : 0;
  }
  const fs::path dir = argv[1];
  std::map<int, std::map<int, nlohmann::json>> cells;  // row, column
  std::map<int, std::string> faults, phases;
  std::map<int, std::map<int, std::string>> promises;
  int n = 0, passed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    nlohmann::json c = nlohmann::json::parse(in, nullptr, false);
    if (c.is_discarded() || !c.contains("row") || !c.contains("column")) {
      std::cerr << "campaign_table: " << e.path().string()
                << ": not a campaign cell (JSON with row and column expected)\n";
      return 3;
    }
    const int r = c["row"].get<int>(), col = c["column"].get<int>();
    faults[r] = c.value("fault", "?");
    phases[col] = c.value("phase", "?");
    promises[r][col] = c.value("promise", "");
    ++n;
    if (c.value("passed", false)) ++passed;
    cells[r][col] = std::move(c);
  }
  if (ec) {
    std::cerr << "campaign_table: cannot list " << dir.string() << ": " << ec.message() << "\n";
    return 3;
  }
  std::ostringstream t;
  t << kBegin << "\n\n"
    << n << " cells, " << passed << " as promised (" << n - passed << " not). Each cell: the "
    << "verdict, the simulator seconds from the fault to both wheels at rest (when they were "
       "moving), the safety and run state after the reaction settled, soi-cartd's exit status "
       "after its SIGTERM when not 0, and frames lost (committed frames not readable after "
       "repair; none unless said).\n\n| fault |";
  for (const auto& [col, name] : phases) t << " " << name << " |";
  t << "\n| --- |";
  for (size_t i = 0; i < phases.size(); ++i) t << " --- |";
  t << "\n";
  for (const auto& [r, name] : faults) {
    t << "| `" << name << "` |";
    for (const auto& [col, ph] : phases) {
      auto it = cells[r].find(col);
      t << " " << (it == cells[r].end() ? "-" : CellText(it->second)) << " |";
    }
    t << "\n";
  }
  t << "\nThe promises checked, by fault (the zigzag column's; other phases differ where the "
       "phase has no run or no motion):\n\n";
  for (const auto& [r, name] : faults) {
    std::string p;
    for (const auto& [col, text] : promises[r]) {
      if (phases[col] == "zigzag") p = text;
    }
    t << "- `" << name << "`: " << p << "\n";
  }
  t << "\n" << kEnd;
  if (argc >= 4 && std::string(argv[2]) == "--doc") {
    const fs::path doc = argv[3];
    std::ifstream in(doc);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const size_t a = text.find(kBegin), b = text.find(kEnd);
    if (a == std::string::npos || b == std::string::npos || b < a) {
      std::cerr << "campaign_table: " << doc.string() << " has no " << kBegin << " ... " << kEnd
                << " section to replace\n";
      return 3;
    }
    text.replace(a, b + std::string(kEnd).size() - a, t.str());
    std::ofstream(doc) << text;
    std::cout << "campaign_table: wrote " << n << " cells into " << doc.string() << "\n";
  } else {
    std::cout << t.str() << "\n";
  }
  return passed == n ? 0 : 1;
}
