#include "soi/common/scene/find.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <string_view>
#include <system_error>

namespace soi::scene {
namespace {

namespace fs = std::filesystem;

// The running program's directory; empty if /proc is not mounted (then only the explicit
// directories are searched, and the error says so by not listing any other).
fs::path SelfDir() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return {};
  return fs::path(std::string(buf, static_cast<std::size_t>(n))).parent_path();
}

std::vector<fs::path> SearchDirs(const std::vector<fs::path>& first_dirs) {
  std::vector<fs::path> dirs;
  auto add = [&dirs](const fs::path& d) {
    if (d.empty()) return;
    if (std::find(dirs.begin(), dirs.end(), d) == dirs.end()) dirs.push_back(d);
  };
  for (const fs::path& d : first_dirs) add(d);
  if (const char* env = std::getenv("SOI_SCENES_PATH")) {
    std::string_view rest(env);
    while (!rest.empty()) {
      const std::size_t colon = rest.find(':');
      add(fs::path(rest.substr(0, colon)));
      rest = colon == std::string_view::npos ? std::string_view() : rest.substr(colon + 1);
    }
  }
  // From the program's own directory up to the root: installed, bin/ sits next to share/; in
  // the build tree the programs sit two or three levels below the build directory.
  for (fs::path a = SelfDir(); !a.empty(); a = a.parent_path()) {
    add(a / "share" / "soi" / "scenes");
    if (a == a.root_path()) break;
  }
  return dirs;
}

}  // namespace

Result<fs::path> FindScene(const std::string& name_or_file,
                           const std::vector<fs::path>& first_dirs) {
  if (name_or_file.empty()) return InvalidArgument("scene: empty name");
  const fs::path given(name_or_file);
  std::error_code ec;
  if (given.has_extension() || given.has_parent_path() || fs::is_regular_file(given, ec))
    return given;
  const std::vector<fs::path> dirs = SearchDirs(first_dirs);
  std::string searched;
  for (const fs::path& d : dirs) {
    fs::path candidate = d / (name_or_file + ".yaml");
    if (fs::is_regular_file(candidate, ec)) return candidate;
    searched += (searched.empty() ? "" : ", ") + d.string();
  }
  return NotFound("no scene '" + name_or_file + "' (" + name_or_file + ".yaml in " +
                  (searched.empty() ? std::string("no directory") : searched) +
                  "; SOI_SCENES_PATH adds directories)");
}

}  // namespace soi::scene
