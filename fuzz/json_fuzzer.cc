// The JSON files the server and the tools read back: object maps (detections.json, map.json), change
// reports (report.json), detection and ground-truth sets; the first byte picks the reader.
#include "common/json_io.h"
#include "fuzz/fuzz_common.h"
#include "proto/message_json.h"
#include "server/detect/detection_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text = smnet::fuzz::AsString(data + 1, size - 1);
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    switch (data[0] % 4) {
      case 0:
        smnet::ObjectMapFromJson(text, "fuzz map.json").Check();
        break;
      case 1:
        smnet::proto::ChangeReportFromJson(text, "fuzz report.json");
        break;
      case 2:
        smnet::detect::DetectionSetFromJson(text, "fuzz detections.json");
        break;
      default:
        smnet::detect::TruthSetFromJson(text, "fuzz truth.json");
        break;
    }
  });
  return 0;
}
