#include "exporters/fbx.h"

#include <sstream>

#include <gtest/gtest.h>

#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

TEST(Fbx, MissingBlenderIsAClearOutputError) {
  ExportOptions options;
  options.blender_path = "/nonexistent/blender";
  EXPECT_TRUE(FindBlender(options).empty());
  std::stringstream out;
  const Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_NE(status.error().message.find("apt-get install blender"), std::string::npos);
  EXPECT_TRUE(out.str().empty());
}

TEST(Fbx, BlenderThatFailsIsReported) {
  // /bin/false stands in for a Blender that crashes: the error says so and nothing is written.
  ExportOptions options;
  options.blender_path = "/bin/false";
  std::stringstream out;
  const Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("Blender failed"), std::string::npos);
  EXPECT_TRUE(out.str().empty());
}

}  // namespace
}  // namespace vid2rig
