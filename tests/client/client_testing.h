// What the client tests share: the per-process DDS domain of tests/proto (CTest runs tests in parallel),
// a scratch folder per test, objects of change reports and a folder of RGB-D frames with frames.json.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "client/rgbd_frame.h"
#include "common/rigid_transform.h"
#include "proto/messages.h"
#include "tests/proto/bus_testing.h"

namespace smnet::client::testing {

using proto::testing::TestBusOptions;
using proto::testing::UniqueName;

// A fresh folder under the system's temporary folder, removed by the destructor.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name);
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& file) const { return (path_ / file).string(); }

 private:
  std::filesystem::path path_;
};

// A 1 x 1 x 1 m box at `center` with yaw 0.
Box3 UnitBox(const Eigen::Vector3d& center);

// An object of a change report; `before`/`after` are left out for added/removed objects.
proto::ObjectChange MakeChange(uint64_t uid, const std::string& label, ObjectState state,
                               const Eigen::Vector3d& before, const Eigen::Vector3d& after);

// A camera looking along world +x from `position`: camera x is world -y, camera y is world -z.
Rigid3d LookingAlongX(const Eigen::Vector3d& position);

// Writes `frames` as NNNNNN_depth.png / NNNNNN_color.png into `dir` with a frames.json of `camera` and
// `poses`, as docs/client.md describes.
void WriteFramesFolder(const std::string& dir, const PinholeCamera& camera, const std::vector<RgbdFrame>& frames,
                       const std::vector<Rigid3d>& poses);

// A camera.width x camera.height frame with every pixel at `depth_mm` and colour (r, g, b) varying by pixel.
RgbdFrame FlatFrame(const PinholeCamera& camera, uint16_t depth_mm);

}  // namespace smnet::client::testing
