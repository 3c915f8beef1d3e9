#include <gtest/gtest.h>

#include <cerrno>

#include "soi/common/core/status.hpp"

namespace soi {
namespace {

Result<int> Half(int x) {
  if (x % 2) return InvalidArgument("odd value " + std::to_string(x));
  return x / 2;
}

Result<int> Quarter(int x) {
  SOI_ASSIGN_OR_RETURN(int h, Half(x));
  return Half(h);
}

Status CheckQuarter(int x) {
  SOI_RETURN_IF_ERROR(Quarter(x).status());
  return Status::Ok();
}

TEST(Status, OkAndError) {
  EXPECT_TRUE(Status::Ok().ok());
  const Status s = Corrupt("index.bin: record 7: CRC mismatch");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_EQ(s.ToString(), "corrupt: index.bin: record 7: CRC mismatch");
  EXPECT_EQ(s.WithContext("run1").message(), "run1: index.bin: record 7: CRC mismatch");
}

TEST(Status, ErrnoMapsSpaceErrors) {
  EXPECT_EQ(ErrnoStatus("write seg", ENOSPC).code(), StatusCode::kOutOfSpace);
  EXPECT_EQ(ErrnoStatus("write seg", EFBIG).code(), StatusCode::kOutOfSpace);
  EXPECT_EQ(ErrnoStatus("open", ENOENT).code(), StatusCode::kNotFound);
  EXPECT_EQ(ErrnoStatus("read", EIO).code(), StatusCode::kIoError);
}

TEST(Result, PropagatesThroughMacros) {
  EXPECT_EQ(Quarter(8).value(), 2);
  const auto r = Quarter(6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "odd value 3");
  EXPECT_TRUE(CheckQuarter(4).ok());
  EXPECT_EQ(CheckQuarter(2).message(), "odd value 1");
}

}  // namespace
}  // namespace soi
