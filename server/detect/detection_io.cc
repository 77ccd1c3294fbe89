#include "server/detect/detection_io.h"

#include <cfloat>
#include <charconv>
#include <cmath>
#include <map>
#include <utility>

#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"

namespace smnet::detect {
namespace {

using nlohmann::json;

constexpr const char* kDetectionsSchema = "smnet.detections";
constexpr const char* kBoxesSchema = "smnet.boxes";
constexpr int kVersion = 1;

std::string Index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

// Checks the in-memory values that a writer turns into JSON, so that only documents the reader accepts
// are written; errors name `what` (the writing function) and the JSON path.
class SetChecker {
 public:
  explicit SetChecker(const char* what) : what_(what) {}

  [[noreturn]] void Fail(const std::string& path, const std::string& message) const {
    throw InputError(std::string(what_) + ": " + path + ": " + message);
  }

  void CheckClasses(const std::vector<std::string>& classes) const {
    if (classes.empty()) Fail("$.classes", "must name at least one class");
    std::map<std::string, size_t> seen;
    for (size_t i = 0; i < classes.size(); ++i) {
      if (classes[i].empty()) Fail(Index("$.classes", i), "must not be empty");
      const auto [it, inserted] = seen.emplace(classes[i], i);
      if (!inserted) {
        Fail(Index("$.classes", i),
             "duplicate class '" + classes[i] + "' (also $.classes[" + std::to_string(it->second) + "])");
      }
    }
  }

  // Checks that the scene ids are non-empty and distinct.
  template <typename Scene>
  void CheckSceneIds(const std::vector<Scene>& scenes) const {
    std::map<std::string, size_t> seen;
    for (size_t i = 0; i < scenes.size(); ++i) {
      const std::string path = Index("$.scenes", i) + ".id";
      if (scenes[i].id.empty()) Fail(path, "must not be empty");
      const auto [it, inserted] = seen.emplace(scenes[i].id, i);
      if (!inserted) {
        Fail(path, "duplicate scene id '" + scenes[i].id + "' (also $.scenes[" + std::to_string(it->second) + "])");
      }
    }
  }

  void CheckLabel(int label, size_t num_classes, const std::string& path) const {
    if (label < 0 || static_cast<size_t>(label) >= num_classes) {
      Fail(path, std::to_string(label) + " is not an index into the " + std::to_string(num_classes) + " classes");
    }
  }

  void CheckBox(const Box3& box, const std::string& path) const {
    if (!box.IsValid()) Fail(path, "invalid box (non-finite, or a size <= 0)");
  }

  void CheckDetection(const Detection& d, size_t num_classes, const std::string& path) const {
    CheckBox(d.box, path + ".box");
    CheckLabel(d.label, num_classes, path + ".label");
    if (!std::isfinite(d.score)) Fail(path + ".score", "must be finite");
    if (!d.class_probabilities.empty()) {
      if (d.class_probabilities.size() != num_classes) {
        Fail(path + ".class_probabilities", "has " + std::to_string(d.class_probabilities.size()) + " values for " +
                                                std::to_string(num_classes) + " classes");
      }
      for (size_t k = 0; k < num_classes; ++k) {
        const float p = d.class_probabilities[k];
        if (!(p >= 0.0f && p <= 1.0f)) Fail(Index(path + ".class_probabilities", k), "must be in [0, 1]");
      }
    }
    for (size_t k = 0; k < d.descriptor.size(); ++k) {
      if (!std::isfinite(d.descriptor[k])) Fail(Index(path + ".descriptor", k), "must be finite");
    }
  }

 private:
  const char* what_;
};

// `values` as JSON numbers with the fewest digits that read back to the same floats: a float widened to
// double prints with up to 17 significant digits, its own shortest decimal has at most 9.
json FloatsToJson(const std::vector<float>& values) {
  json array = json::array();
  for (const float value : values) {
    char text[32];
    const char* end = std::to_chars(text, text + sizeof(text), value).ptr;
    double shortest = 0.0;
    std::from_chars(text, end, shortest);
    array.push_back(shortest);
  }
  return array;
}

// Reads "classes" and returns the names; `index` receives each name's position.
std::vector<std::string> ReadClasses(const JsonReader& reader, const json& doc, std::map<std::string, int>* index) {
  const json& classes = reader.Array(reader.Field(doc, "$", "classes"), "$.classes");
  if (classes.empty()) reader.Fail("$.classes", "must name at least one class");
  std::vector<std::string> names;
  for (size_t i = 0; i < classes.size(); ++i) {
    const std::string path = Index("$.classes", i);
    std::string name = reader.String(classes[i], path);
    if (name.empty()) reader.Fail(path, "must not be empty");
    const auto [it, inserted] = index->emplace(name, static_cast<int>(i));
    if (!inserted) {
      reader.Fail(path, "duplicate class '" + name + "' (also $.classes[" + std::to_string(it->second) + "])");
    }
    names.push_back(std::move(name));
  }
  return names;
}

// Reads the "label" name of `value` at `path` as its index in the classes.
int ReadLabel(const JsonReader& reader, const json& value, const std::string& path,
              const std::map<std::string, int>& index) {
  const std::string name = reader.String(reader.Field(value, path, "label"), path + ".label");
  const auto it = index.find(name);
  if (it == index.end()) reader.Fail(path + ".label", "unknown class '" + name + "' (not in $.classes)");
  return it->second;
}

// Reads the id of the scene at `path`, which must differ from every id in `seen` (id -> scene path).
std::string ReadSceneId(const JsonReader& reader, const json& scene, const std::string& path,
                        std::map<std::string, std::string>* seen) {
  std::string id = reader.String(reader.Field(scene, path, "id"), path + ".id");
  if (id.empty()) reader.Fail(path + ".id", "must not be empty");
  const auto [it, inserted] = seen->emplace(id, path);
  if (!inserted) reader.Fail(path + ".id", "duplicate scene id '" + id + "' (also " + it->second + ")");
  return id;
}

const json& ReadScenes(const JsonReader& reader, const json& doc) {
  return reader.Array(reader.Field(doc, "$", "scenes"), "$.scenes");
}

}  // namespace

std::string DetectionSetToJson(const DetectionSet& set, int indent) {
  const SetChecker check("DetectionSetToJson");
  check.CheckClasses(set.classes);
  check.CheckSceneIds(set.scenes);
  json scenes = json::array();
  for (size_t s = 0; s < set.scenes.size(); ++s) {
    json detections = json::array();
    for (size_t i = 0; i < set.scenes[s].detections.size(); ++i) {
      const Detection& d = set.scenes[s].detections[i];
      check.CheckDetection(d, set.classes.size(), Index(Index("$.scenes", s) + ".detections", i));
      json entry{{"box", BoxToJsonValue(d.box)}, {"label", set.classes[d.label]}, {"score", d.score}};
      if (!d.class_probabilities.empty()) entry["class_probabilities"] = FloatsToJson(d.class_probabilities);
      if (!d.descriptor.empty()) entry["descriptor"] = FloatsToJson(d.descriptor);
      if (d.candidate) entry["candidate"] = true;
      detections.push_back(std::move(entry));
    }
    scenes.push_back(json{{"id", set.scenes[s].id}, {"detections", std::move(detections)}});
  }
  const json doc{
      {"schema", kDetectionsSchema}, {"version", kVersion}, {"classes", set.classes}, {"scenes", std::move(scenes)}};
  return doc.dump(indent);
}

std::string TruthSetToJson(const TruthSet& set, int indent) {
  const SetChecker check("TruthSetToJson");
  check.CheckClasses(set.classes);
  check.CheckSceneIds(set.scenes);
  json scenes = json::array();
  for (size_t s = 0; s < set.scenes.size(); ++s) {
    json boxes = json::array();
    for (size_t i = 0; i < set.scenes[s].boxes.size(); ++i) {
      const GroundTruthBox& b = set.scenes[s].boxes[i];
      const std::string path = Index(Index("$.scenes", s) + ".boxes", i);
      check.CheckBox(b.box, path + ".box");
      check.CheckLabel(b.label, set.classes.size(), path + ".label");
      boxes.push_back(json{{"box", BoxToJsonValue(b.box)}, {"label", set.classes[b.label]}});
    }
    scenes.push_back(json{{"id", set.scenes[s].id}, {"boxes", std::move(boxes)}});
  }
  const json doc{
      {"schema", kBoxesSchema}, {"version", kVersion}, {"classes", set.classes}, {"scenes", std::move(scenes)}};
  return doc.dump(indent);
}

DetectionSet DetectionSetFromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kDetectionsSchema, kVersion);
  DetectionSet set;
  std::map<std::string, int> class_index;
  set.classes = ReadClasses(reader, doc, &class_index);
  const size_t num_classes = set.classes.size();
  const json& scenes = ReadScenes(reader, doc);
  std::map<std::string, std::string> seen_ids;
  for (size_t s = 0; s < scenes.size(); ++s) {
    const std::string scene_path = Index("$.scenes", s);
    DetectionScene scene;
    scene.id = ReadSceneId(reader, scenes[s], scene_path, &seen_ids);
    const std::string detections_path = scene_path + ".detections";
    const json& detections = reader.Array(reader.Field(scenes[s], scene_path, "detections"), detections_path);
    for (size_t i = 0; i < detections.size(); ++i) {
      const std::string path = Index(detections_path, i);
      const json& entry = detections[i];
      Detection d;
      d.box = reader.Box(reader.Field(entry, path, "box"), path + ".box");
      d.label = ReadLabel(reader, entry, path, class_index);
      d.score = reader.Number(reader.Field(entry, path, "score"), path + ".score");
      d.class_probabilities =
          reader.OptionalFloats(entry, path, "class_probabilities", num_classes, 0.0, 1.0, "must be in [0, 1]");
      d.descriptor =
          reader.OptionalFloats(entry, path, "descriptor", 0, -FLT_MAX, FLT_MAX, "is outside the range of a float");
      if (entry.contains("candidate")) d.candidate = reader.Bool(entry["candidate"], path + ".candidate");
      scene.detections.push_back(std::move(d));
    }
    set.scenes.push_back(std::move(scene));
  }
  return set;
}

TruthSet TruthSetFromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kBoxesSchema, kVersion);
  TruthSet set;
  std::map<std::string, int> class_index;
  set.classes = ReadClasses(reader, doc, &class_index);
  const json& scenes = ReadScenes(reader, doc);
  std::map<std::string, std::string> seen_ids;
  for (size_t s = 0; s < scenes.size(); ++s) {
    const std::string scene_path = Index("$.scenes", s);
    TruthScene scene;
    scene.id = ReadSceneId(reader, scenes[s], scene_path, &seen_ids);
    const std::string boxes_path = scene_path + ".boxes";
    const json& boxes = reader.Array(reader.Field(scenes[s], scene_path, "boxes"), boxes_path);
    for (size_t i = 0; i < boxes.size(); ++i) {
      const std::string path = Index(boxes_path, i);
      GroundTruthBox b;
      b.box = reader.Box(reader.Field(boxes[i], path, "box"), path + ".box");
      b.label = ReadLabel(reader, boxes[i], path, class_index);
      scene.boxes.push_back(b);
    }
    set.scenes.push_back(std::move(scene));
  }
  return set;
}

void WriteDetectionSet(const std::string& path, const DetectionSet& set) {
  WriteFileAtomically(path, DetectionSetToJson(set));
}

void WriteTruthSet(const std::string& path, const TruthSet& set) { WriteFileAtomically(path, TruthSetToJson(set)); }

DetectionSet ReadDetectionSet(const std::string& path) { return DetectionSetFromJson(ReadFileToString(path), path); }

TruthSet ReadTruthSet(const std::string& path) { return TruthSetFromJson(ReadFileToString(path), path); }

DetectionEvalSummary EvaluateFiles(const DetectionSet& predictions, const TruthSet& truth,
                                   const DetectionEvalOptions& options) {
  const SetChecker check_truth("EvaluateFiles: ground truth");
  check_truth.CheckClasses(truth.classes);
  check_truth.CheckSceneIds(truth.scenes);
  const SetChecker check_predictions("EvaluateFiles: predictions");
  check_predictions.CheckClasses(predictions.classes);
  check_predictions.CheckSceneIds(predictions.scenes);

  std::map<std::string, int> truth_class;
  for (size_t c = 0; c < truth.classes.size(); ++c) truth_class.emplace(truth.classes[c], static_cast<int>(c));
  std::vector<int> to_truth_class;
  for (size_t c = 0; c < predictions.classes.size(); ++c) {
    const auto it = truth_class.find(predictions.classes[c]);
    if (it == truth_class.end()) {
      check_predictions.Fail(Index("$.classes", c),
                             "class '" + predictions.classes[c] + "' is not a ground-truth class");
    }
    to_truth_class.push_back(it->second);
  }

  std::map<std::string, size_t> truth_scene;
  for (size_t s = 0; s < truth.scenes.size(); ++s) truth_scene.emplace(truth.scenes[s].id, s);
  std::vector<const DetectionScene*> scene_predictions(truth.scenes.size(), nullptr);
  for (size_t s = 0; s < predictions.scenes.size(); ++s) {
    const auto it = truth_scene.find(predictions.scenes[s].id);
    if (it == truth_scene.end()) {
      check_predictions.Fail(Index("$.scenes", s) + ".id",
                             "scene '" + predictions.scenes[s].id + "' is not in the ground truth");
    }
    scene_predictions[it->second] = &predictions.scenes[s];
  }

  DetectionEvalOptions eval_options = options;
  eval_options.num_classes = static_cast<int>(truth.classes.size());
  DetectionEvaluator evaluator(eval_options);
  const size_t num_classes = predictions.classes.size();
  for (size_t s = 0; s < truth.scenes.size(); ++s) {
    std::vector<Detection> detections;
    if (scene_predictions[s] != nullptr) {
      detections = scene_predictions[s]->detections;
      for (size_t i = 0; i < detections.size(); ++i) {
        Detection& d = detections[i];
        const std::string path = "scene '" + truth.scenes[s].id + "' detection " + std::to_string(i);
        check_predictions.CheckLabel(d.label, num_classes, path + " label");
        d.label = to_truth_class[d.label];
        if (d.class_probabilities.empty()) continue;
        if (d.class_probabilities.size() != num_classes) {
          check_predictions.Fail(path, std::to_string(d.class_probabilities.size()) + " class probabilities for " +
                                           std::to_string(num_classes) + " classes");
        }
        std::vector<float> remapped(truth.classes.size(), 0.0f);
        for (size_t c = 0; c < num_classes; ++c) remapped[to_truth_class[c]] = d.class_probabilities[c];
        d.class_probabilities = std::move(remapped);
      }
    }
    try {
      evaluator.AddScene(detections, truth.scenes[s].boxes);
    } catch (const InputError& e) {
      throw InputError("EvaluateFiles: scene '" + truth.scenes[s].id + "': " + e.what());
    }
  }
  return evaluator.Summarize();
}

}  // namespace smnet::detect
