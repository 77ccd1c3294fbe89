// Files of detections and of ground-truth boxes over many scenes, and their evaluation; the schemas
// (smnet.detections and smnet.boxes, version 1) are documented in docs/formats.md.
//
// Detections:   {"schema": "smnet.detections", "version": 1, "classes": ["chair", ...],
//                "scenes": [{"id": "test-00000/a", "detections": [{"box": Box3, "label": "chair",
//                 "score": 0.97, "class_probabilities": [...], "descriptor": [...], "candidate": true}]}]}
//               ("candidate" only on a detection below the detector's threshold: Detection::candidate)
// Ground truth: {"schema": "smnet.boxes", "version": 1, "classes": [...],
//                "scenes": [{"id": "test-00000/a", "boxes": [{"box": Box3, "label": "chair"}]}]}
//
// Boxes are in each scene's own frame (metres, z up). Labels are class names in the files and indices
// into `classes` in memory. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "server/detect/detection.h"
#include "server/detect/detection_metrics.h"

namespace smnet::detect {

struct DetectionScene {
  std::string id;
  std::vector<Detection> detections;
};

// Predictions over scenes: class names (distinct, non-empty) in label order, and scenes with distinct,
// non-empty ids. A detection's class_probabilities is empty or has one value in [0, 1] per class.
struct DetectionSet {
  std::vector<std::string> classes;
  std::vector<DetectionScene> scenes;
};

struct TruthScene {
  std::string id;
  std::vector<GroundTruthBox> boxes;
};

// Ground truth over scenes, with the same rules for classes and scene ids as DetectionSet.
struct TruthSet {
  std::vector<std::string> classes;
  std::vector<TruthScene> scenes;
};

// JSON text (pretty when `indent` >= 0). Throws InputError naming the JSON path of the first value that
// cannot be written or would not read back: a duplicate or empty class name or scene id, a label outside
// the classes, an invalid box, a non-finite number, class probabilities of the wrong length or outside [0, 1].
std::string DetectionSetToJson(const DetectionSet& set, int indent = 1);
std::string TruthSetToJson(const TruthSet& set, int indent = 1);

// Parses and validates a document; every error is an InputError "<source>: <JSON path>: what is wrong"
// (for example "pred.json: $.scenes[3].detections[0].score: must be finite"). Unknown label names,
// duplicate class names or scene ids, wrong lengths and non-finite numbers are errors; a detection's score
// may be any finite number.
DetectionSet DetectionSetFromJson(const std::string& json, const std::string& source);
TruthSet TruthSetFromJson(const std::string& json, const std::string& source);

// Writes atomically (temporary file, fsync, rename); throws InputError naming the path on failure.
void WriteDetectionSet(const std::string& path, const DetectionSet& set);
void WriteTruthSet(const std::string& path, const TruthSet& set);
DetectionSet ReadDetectionSet(const std::string& path);
TruthSet ReadTruthSet(const std::string& path);

// Evaluates `predictions` against `truth` with a DetectionEvaluator over truth's classes:
// options.num_classes is replaced by truth.classes.size(), the rest of `options` is used as given.
// Scenes are matched by id and added in truth's order; a truth scene without a prediction scene counts
// with no detections. Prediction labels and class probabilities are mapped to truth's classes by name
// (a truth class the predictions do not name gets probability 0). Throws InputError when a prediction
// scene id or class name is not in `truth`, and OptionsError for bad options.
DetectionEvalSummary EvaluateFiles(const DetectionSet& predictions, const TruthSet& truth,
                                   const DetectionEvalOptions& options);

}  // namespace smnet::detect
