// Parsing one section of a cart config in option tests: the options a Parse*Options function
// reads from `section` of a YAML text, and the Document's status after it.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <utility>

#include "soi/common/config/yaml.hpp"
#include "soi/common/core/status.hpp"

namespace soi::test {

template <typename Options>
struct ParsedSection {
  Options options;
  Status status;
};

// `parse` is a Parse*Options function: Options(const config::Node&).
template <typename ParseFn>
auto ParseSection(const std::string& yaml, const char* section, ParseFn parse)
    -> ParsedSection<decltype(parse(std::declval<const config::Node&>()))> {
  ParsedSection<decltype(parse(std::declval<const config::Node&>()))> p;
  auto doc = config::Document::LoadString(yaml, "cart.yaml");
  EXPECT_TRUE(doc.ok()) << doc.status().ToString();
  if (!doc.ok()) return p;
  p.options = parse(doc->root()[section]);
  p.status = doc->status();
  return p;
}

}  // namespace soi::test
