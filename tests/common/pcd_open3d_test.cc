// ReadPcd on files that another implementation wrote: Open3D's PCD writer, in its three data layouts.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <open3d/geometry/PointCloud.h>
#include <open3d/io/PointCloudIO.h>

#include "common/pcd_io.h"

namespace smnet {
namespace {

namespace fs = std::filesystem;

TEST(PcdOpen3d, ReadsWhatOpen3dWritesInEveryLayout) {
  open3d::geometry::PointCloud written;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coordinate(-4.0, 4.0);
  std::uniform_int_distribution<int> channel(0, 255);
  for (int i = 0; i < 2000; ++i) {
    written.points_.emplace_back(coordinate(rng), coordinate(rng), 0.5 * coordinate(rng));
    written.colors_.emplace_back(channel(rng) / 255.0, channel(rng) / 255.0, channel(rng) / 255.0);
  }
  const fs::path dir = fs::temp_directory_path() / ("smnet_pcd_open3d_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  struct Layout {
    const char* name;
    bool ascii;
    bool compressed;
  };
  for (const Layout& layout : {Layout{"ascii", true, false}, Layout{"binary", false, false}, Layout{"compressed", false, true}}) {
    SCOPED_TRACE(layout.name);
    const std::string path = (dir / (std::string(layout.name) + ".pcd")).string();
    ASSERT_TRUE(open3d::io::WritePointCloud(path, written, open3d::io::WritePointCloudOption(layout.ascii, layout.compressed)));
    const PointCloud read = ReadPcd(path);
    ASSERT_EQ(read.size(), written.points_.size());
    ASSERT_TRUE(read.HasColors());
    for (size_t i = 0; i < read.size(); ++i) {
      // Open3D writes float positions (ascii with enough digits to read them back within a micrometre).
      ASSERT_NEAR(read.positions[i].x(), written.points_[i].x(), 1e-6) << i;
      ASSERT_NEAR(read.positions[i].y(), written.points_[i].y(), 1e-6) << i;
      ASSERT_NEAR(read.positions[i].z(), written.points_[i].z(), 1e-6) << i;
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(read.colors[i][c], static_cast<int>(std::lround(written.colors_[i][c] * 255.0))) << i << " channel " << c;
      }
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smnet
