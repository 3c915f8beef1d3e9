// Where a scene named on a command line (or in a cart config) lives. The built-in scenes are
// found at run time, relative to the running program, so the same binary works from the build
// tree and installed: /usr/bin/soi finds /usr/share/soi/scenes, build/host/cli/soi finds
// build/share/soi/scenes (a link to the source's scenes/, made at configure time). No build or
// source path is compiled in. Free functions; thread-safe (they read the environment and the
// file system only).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "soi/common/core/status.hpp"

namespace soi::scene {

// The scene file `name_or_file` stands for.
// - A path with an extension or a directory part, or an existing file, is used as given (it is
//   not checked: LoadScene reports what is wrong with it).
// - A bare name is looked up as NAME.yaml in, in order: each of `first_dirs` (a program's own
//   option such as soi-sim's --scenes-dir), each directory of the environment variable
//   SOI_SCENES_PATH (colon-separated, empty entries skipped), then `<A>/share/soi/scenes` for the
//   running program's directory and each directory above it (from /proc/self/exe).
// A bare name found nowhere is kNotFound naming the name and every directory searched.
Result<std::filesystem::path> FindScene(const std::string& name_or_file,
                                        const std::vector<std::filesystem::path>& first_dirs = {});

}  // namespace soi::scene
