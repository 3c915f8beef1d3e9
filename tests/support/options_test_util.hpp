// Checks shared by the option structs' tests: an option struct's Validate() rejects a value with
// kInvalidArgument and a message naming the field.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "soi/common/core/status.hpp"

namespace soi::testing {

template <class Options>
void ExpectRejected(const Options& options, const std::string& field) {
  const Status s = options.Validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << field << ": " << s.ToString();
  EXPECT_NE(s.message().find(field), std::string::npos)
      << "the message should name " << field << ": " << s.message();
}

}  // namespace soi::testing
