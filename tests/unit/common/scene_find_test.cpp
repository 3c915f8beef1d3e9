// FindScene: files are used as given, bare names are looked up on SOI_SCENES_PATH and then in
// share/soi/scenes above the running program (here the build tree's link to scenes/), and a
// miss names every directory searched.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "soi/common/scene/find.hpp"

namespace soi::scene {
namespace {

namespace fs = std::filesystem;

// A fresh directory with SOI_SCENES_PATH saved on entry and restored on exit, so each test sets
// the variable it needs.
class FindSceneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "soi-find-scene-XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    if (const char* v = std::getenv("SOI_SCENES_PATH")) saved_ = v;
    unsetenv("SOI_SCENES_PATH");
  }
  void TearDown() override {
    if (saved_) {
      setenv("SOI_SCENES_PATH", saved_->c_str(), 1);
    } else {
      unsetenv("SOI_SCENES_PATH");
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path Make(const fs::path& rel) {
    fs::path p = dir_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << "format_version: 1\n";
    return p;
  }

  fs::path dir_;
  std::optional<std::string> saved_;
};

TEST_F(FindSceneTest, PathsAndFilesAreUsedAsGiven) {
  for (const std::string given : {"nowhere.yaml", "some/dir/scene", "./office"}) {
    auto p = FindScene(given);
    ASSERT_TRUE(p.ok()) << given << ": " << p.status().ToString();
    EXPECT_EQ(*p, fs::path(given));
  }
  // A bare name that is an existing file in the working directory is that file.
  Make("plain");
  const fs::path cwd = fs::current_path();
  fs::current_path(dir_);
  auto p = FindScene("plain");
  fs::current_path(cwd);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(*p, fs::path("plain"));
}

TEST_F(FindSceneTest, BareNamesComeFromTheScenePathInOrder) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  Make("b/hall.yaml");
  Make("a/both.yaml");
  Make("b/both.yaml");
  // Empty entries are skipped, not taken as the working directory.
  setenv("SOI_SCENES_PATH", (":" + a.string() + "::" + b.string() + ":").c_str(), 1);
  auto hall = FindScene("hall");
  ASSERT_TRUE(hall.ok()) << hall.status().ToString();
  EXPECT_EQ(*hall, b / "hall.yaml");
  auto both = FindScene("both");
  ASSERT_TRUE(both.ok()) << both.status().ToString();
  EXPECT_EQ(*both, a / "both.yaml");
  // A program's own directories come before the environment's.
  auto first = FindScene("both", {b});
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(*first, b / "both.yaml");
}

// The build tree has share/soi/scenes (a link to the source's scenes/) above this test program,
// as an install has it next to bin/.
TEST_F(FindSceneTest, BuiltInScenesAreFoundRelativeToTheProgram) {
  auto office = FindScene("office");
  ASSERT_TRUE(office.ok()) << office.status().ToString();
  EXPECT_EQ(office->filename(), "office.yaml");
  EXPECT_EQ(office->parent_path().filename(), "scenes");
  EXPECT_TRUE(fs::is_regular_file(*office));
  // The environment wins over the built-in copy.
  const fs::path mine = Make("over/office.yaml");
  setenv("SOI_SCENES_PATH", (dir_ / "over").c_str(), 1);
  auto over = FindScene("office");
  ASSERT_TRUE(over.ok()) << over.status().ToString();
  EXPECT_EQ(*over, mine);
}

TEST_F(FindSceneTest, AMissNamesTheNameAndEveryDirectorySearched) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  fs::create_directories(a);
  setenv("SOI_SCENES_PATH", (a.string() + ":" + b.string()).c_str(), 1);
  auto p = FindScene("no-such-scene", {dir_ / "first"});
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), StatusCode::kNotFound);
  const std::string& m = p.status().message();
  EXPECT_NE(m.find("'no-such-scene'"), std::string::npos) << m;
  for (const fs::path& d : {dir_ / "first", a, b})
    EXPECT_NE(m.find(d.string()), std::string::npos) << d << " in: " << m;
  EXPECT_NE(m.find("share/soi/scenes"), std::string::npos) << m;
  EXPECT_NE(m.find("SOI_SCENES_PATH"), std::string::npos) << m;
}

TEST_F(FindSceneTest, AnEmptyNameIsRefused) {
  auto p = FindScene("");
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace soi::scene
