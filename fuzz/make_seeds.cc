// Writes the committed seed corpus of the fuzz targets (fuzz/corpus/<target>/): small valid inputs made by
// the project's own writers, so that the fuzzers start from the formats' real structure.
// Usage: make_seeds CORPUS_DIR
#include <filesystem>
#include <fstream>
#include <iostream>

#include "common/draco_codec.h"
#include "common/json_io.h"
#include "common/ply_io.h"
#include "proto/message_json.h"
#include "server/detect/detection_io.h"

namespace {

namespace fs = std::filesystem;

void Write(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

smnet::PointCloud SmallCloud(bool colors) {
  smnet::PointCloud cloud;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3f p(0.1f * static_cast<float>(i % 7), 0.05f * static_cast<float>(i % 5), 0.02f * i);
    if (colors) {
      cloud.Add(p, smnet::Rgb(static_cast<uint8_t>(i * 5), 100, 200));
    } else {
      cloud.positions.push_back(p);
    }
  }
  return cloud;
}

smnet::Box3 SomeBox() {
  smnet::Box3 box;
  box.center = Eigen::Vector3d(1.0, 2.0, 0.4);
  box.size = Eigen::Vector3d(0.5, 0.6, 0.8);
  box.yaw = 0.3;
  return box;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds CORPUS_DIR\n";
    return 2;
  }
  const fs::path dir = argv[1];
  // The draco target's two modes (its first byte): a whole frame, or flags, point count and payload.
  const auto frame_seeds = [&](const std::string& name, const std::vector<uint8_t>& frame) {
    Write(dir / "draco_frame_fuzzer" / (name + "_frame"), std::string(1, '\0') + std::string(frame.begin(), frame.end()));
    std::string wrapped = std::string(1, '\1') + static_cast<char>(frame[6]);
    wrapped.append(frame.begin() + 8, frame.begin() + 12);
    wrapped.append(frame.begin() + smnet::kFrameHeaderBytes, frame.end());
    Write(dir / "draco_frame_fuzzer" / (name + "_payload"), wrapped);
  };
  for (const bool colors : {false, true}) {
    const std::vector<uint8_t> frame = smnet::EncodePointCloud(SmallCloud(colors), smnet::DracoEncodeOptions());
    frame_seeds(colors ? "colored" : "plain", frame);
    const fs::path ply = dir / "ply_fuzzer" / (colors ? "binary_colored.ply" : "binary.ply");
    fs::create_directories(ply.parent_path());
    smnet::WritePly(ply.string(), SmallCloud(colors));
  }
  frame_seeds("empty", smnet::EncodePointCloud(smnet::PointCloud(), smnet::DracoEncodeOptions()));
  Write(dir / "ply_fuzzer" / "ascii_mesh.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n");

  // PCD in its three layouts: an organised ascii cloud with a missing return, binary records with a
  // skipped field, and binary_compressed (one LZF literal run holding the transposed fields).
  const std::string pcd_head = "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n";
  Write(dir / "pcd_fuzzer" / "ascii.pcd", pcd_head + "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
                                          "0 0 0 16711680\n1 0 0 65280\nnan nan nan 0\n0 1 0.5 255\n");
  std::string binary = "FIELDS x y z intensity rgb\nSIZE 4 4 4 2 4\nTYPE F F F U F\nWIDTH 2\nHEIGHT 1\nDATA binary\n";
  std::string fields;
  for (int i = 0; i < 2; ++i) {
    const float xyz[3] = {0.5f * i, 1.0f, 2.0f};
    const uint16_t intensity = 7;
    const uint32_t rgb = 0x00123456u * (i + 1);
    binary.append(reinterpret_cast<const char*>(xyz), 12);
    binary.append(reinterpret_cast<const char*>(&intensity), 2);
    binary.append(reinterpret_cast<const char*>(&rgb), 4);
  }
  Write(dir / "pcd_fuzzer" / "binary.pcd", binary);
  const float positions[6] = {0.0f, 1.0f, 2.0f, 3.0f, 0.5f, 0.5f};  // all x, then all y, then all z
  const uint32_t colors[2] = {0x00102030u, 0x00405060u};
  std::string compressed = pcd_head + "WIDTH 2\nHEIGHT 1\nDATA binary_compressed\n";
  const uint32_t sizes[2] = {1 + 32, 32};
  compressed.append(reinterpret_cast<const char*>(sizes), 8);
  compressed.push_back(31);
  compressed.append(reinterpret_cast<const char*>(positions), 24);
  compressed.append(reinterpret_cast<const char*>(colors), 8);
  Write(dir / "pcd_fuzzer" / "compressed.pcd", compressed);

  smnet::ObjectMap map;
  map.env = smnet::EnvId("flat");
  map.tour = smnet::TourId("a");
  map.descriptor_dim = 2;
  map.objects.push_back({smnet::ObjectUid(3), SomeBox(), "chair", 0.9, {0.5f, -1.0f}});
  Write(dir / "json_fuzzer" / "object_map", std::string(1, '\0') + smnet::ObjectMapToJson(map));

  smnet::proto::ChangeReport report;
  report.environment = "flat";
  report.tour_a = "a";
  report.tour_b = "b";
  report.aligned = true;
  smnet::proto::ObjectChange change;
  change.uid = 3;
  change.label = "chair";
  change.state = smnet::ObjectState::kMoved;
  change.has_before = change.has_after = true;
  change.before = change.after = SomeBox();
  report.objects.push_back(change);
  Write(dir / "json_fuzzer" / "report", std::string(1, '\1') + smnet::proto::ChangeReportToJson(report));

  smnet::detect::DetectionSet detections;
  detections.classes = {"chair", "bed"};
  smnet::detect::Detection detection;
  detection.box = SomeBox();
  detection.label = 1;
  detection.score = 0.7;
  detections.scenes.push_back({"test-00000/a", {detection}});
  Write(dir / "json_fuzzer" / "detections", std::string(1, '\2') + smnet::detect::DetectionSetToJson(detections));
  smnet::detect::TruthSet truth;
  truth.classes = detections.classes;
  smnet::detect::GroundTruthBox box;
  box.box = SomeBox();
  box.label = 0;
  truth.scenes.push_back({"test-00000/a", {box}});
  Write(dir / "json_fuzzer" / "truth", std::string(1, '\3') + smnet::detect::TruthSetToJson(truth));

  Write(dir / "yaml_options_fuzzer" / "all.yaml",
        "decode: {max_points: 1000, max_payload_bytes: 100000}\n"
        "encode: {position_bits: 11, speed: 10}\n"
        "chunking:\n  max_points_per_chunk: 500\n  encode: {position_bits: 12}\n"
        "voxel_grid: {voxel_size: 0.03}\n");
  // Operation scripts of service_handlers_fuzzer: a chunk is {0, env, tour, upload, chunk, how}, a commit
  // {2, env, tour, upload, how}, a tick {4, 0, 0, 0} and a restart {5, 0, 0, 0, 0}; env 0 is "home", tour 2
  // "a" and 3 "b"; the service's three uploads have 2, 3 and 4 chunks.
  const std::string tick = {4, 0, 0, 0}, restart = {5, 0, 0, 0, 0};
  auto upload = [](char tour, char which, int chunks) {
    std::string ops;
    for (int i = 0; i < chunks; ++i) ops += std::string{0, 0, tour, which, static_cast<char>(i), 0};
    return ops + std::string{2, 0, tour, which, 0};
  };
  Write(dir / "service_handlers_fuzzer" / "one_tour", upload(2, 0, 2) + tick);
  Write(dir / "service_handlers_fuzzer" / "two_tours", upload(2, 1, 3) + tick + upload(3, 2, 4) + tick);
  Write(dir / "service_handlers_fuzzer" / "other_content", upload(2, 0, 2) + upload(2, 1, 3) + tick);
  Write(dir / "service_handlers_fuzzer" / "restart_mid_upload",
        std::string{0, 0, 2, 2, 0, 0} + restart + upload(2, 2, 4) + tick + std::string{3, 0, 2, 0, 0, 0});
  std::cout << "seeds written under " << dir.string() << "\n";
  return 0;
}
