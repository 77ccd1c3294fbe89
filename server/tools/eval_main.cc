// smnet-eval: scores smnet's stages. `smnet-eval detect` gives per-class AP at 3D IoU 0.25 and 0.5, mAP
// and Object Map Quality, either of a model on a dataset split or of two JSON files (docs/formats.md);
// `smnet-eval match` gives the re-identification metrics of section 5 for matchers on a split's object maps;
// `smnet-eval tables` writes the paper's tables on our data; `smnet-eval changes` compares a server's change
// report with its episode's ground truth, or runs a split through the server's change step and scores it
// object by object.
#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/logging.h"
#include "common/options.h"
#include "server/detect/detection_io.h"
#include "server/detect/detector.h"
#include "server/detect/tools/episode_scenes.h"
#include "server/detect/tools/scan_variants.h"
#include "proto/message_json.h"
#include "server/match/hungarian_matchers.h"
#include "server/match/tools/match_data.h"
#include "server/match/tools/pr_curve.h"
#include "server/match/tools/report_truth.h"
#include "server/service/service_options.h"
#include "server/service/tour_pipeline.h"

namespace smnet::detect {
namespace {

struct DetectArgs {
  std::string pred, gt;
  std::string dataset, split = "test", model;
  std::string config = "configs/detector.yaml", section = "val_detector";
  std::string categories = "configs/categories.yaml";
  int max_episodes = 0;
  std::string save_pred, save_gt, report;
  std::vector<double> score_thresholds;
  double threshold = -1.0;
  bool per_class_proposals = false;
  std::string variant;
};

// The predictions with score at least `threshold`.
DetectionSet AboveScore(const DetectionSet& predictions, double threshold) {
  DetectionSet kept;
  kept.classes = predictions.classes;
  for (const DetectionScene& scene : predictions.scenes) {
    DetectionScene above{scene.id, {}};
    for (const Detection& d : scene.detections) {
      if (d.score >= threshold) above.detections.push_back(d);
    }
    kept.scenes.push_back(std::move(above));
  }
  return kept;
}

int EvalDetect(const DetectArgs& args) {
  DetectionSet predictions;
  TruthSet truth;
  if (!args.pred.empty() || !args.gt.empty()) {
    if (args.pred.empty() || args.gt.empty()) throw InputError("detect: --pred and --gt go together");
    predictions = ReadDetectionSet(args.pred);
    truth = ReadTruthSet(args.gt);
  } else {
    if (args.dataset.empty() || args.model.empty()) {
      throw InputError("detect: give --pred and --gt, or --dataset and --model");
    }
    DetectorOptions options;
    ReadOptions(OptionsNode::LoadFile(args.config).Child(args.section), &options);
    if (args.threshold >= 0.0) options.score_threshold = args.threshold;
    const Detector detector(args.model, options);
    const std::vector<std::string> catalog = CatalogClassNames(args.categories);
    if (catalog != detector.class_names()) {
      throw InputError(args.model + ": its classes are not those of " + args.categories);
    }
    const sim::Dataset dataset(args.dataset);
    const sim::Split split = sim::ParseSplit(args.split);
    const std::vector<sim::ManifestEntry> entries = dataset.Episodes(split);
    const size_t count = args.max_episodes > 0 ? std::min(entries.size(), static_cast<size_t>(args.max_episodes))
                                               : entries.size();
    predictions.classes = detector.class_names();
    const ScanVariant variant = ParseScanVariant(args.variant);
    std::vector<LabeledScene> all;
    double seconds = 0.0;
    int64_t points = 0;
    for (size_t i = 0; i < count; ++i) {
      for (LabeledScene& scene : EpisodeScenes(dataset.Load(entries[i].id))) {
        ApplyScanVariant(variant, &scene);
        DetectionSummary summary;
        // The section's detections: a candidate (below its threshold) is no object of the product.
        predictions.scenes.push_back({scene.id, WithoutCandidates(detector.Detect(scene.cloud, &summary))});
        spdlog::debug("{}: {}", scene.id, summary.BriefReport());
        seconds += summary.seconds;
        points += summary.input_points;
        scene.cloud = PointCloud();
        all.push_back(std::move(scene));
      }
      spdlog::info("{}/{} episodes, {:.1f} s per tour", i + 1, count, seconds / static_cast<double>(all.size()));
    }
    truth = ToTruthSet(all, detector.class_names());
    spdlog::info("detected {} tours ({} points, variant {}) in {:.1f} s", all.size(), points, variant.Name(), seconds);
  }
  if (!args.save_pred.empty()) WriteDetectionSet(args.save_pred, predictions);
  if (!args.save_gt.empty()) WriteTruthSet(args.save_gt, truth);
  DetectionEvalOptions eval;
  eval.num_classes = static_cast<int>(truth.classes.size());
  eval.per_class_proposals = args.per_class_proposals;
  const DetectionEvalSummary summary = EvaluateFiles(predictions, truth, eval);
  std::string report = summary.BriefReport(truth.classes);
  if (!args.score_thresholds.empty()) {
    // The object map's confidence threshold: each candidate scored on the predictions above it.
    char line[160];
    std::snprintf(line, sizeof(line), "\n%9s %11s %8s %8s %8s %8s\n", "threshold", "predictions", "P@25",
                  "R@25", "mAP@25", "OMQ");
    report += line;
    for (double threshold : args.score_thresholds) {
      const DetectionSet kept = AboveScore(predictions, threshold);
      int64_t count = 0;
      for (const DetectionScene& scene : kept.scenes) count += static_cast<int64_t>(scene.detections.size());
      const DetectionEvalSummary s = EvaluateFiles(kept, truth, eval);
      std::snprintf(line, sizeof(line), "%9.3f %11lld %8.4f %8.4f %8.4f %8.4f\n", threshold,
                    static_cast<long long>(count), s.thresholds[0].precision, s.thresholds[0].recall,
                    s.thresholds[0].mean_average_precision, s.omq.omq);
      report += line;
    }
  }
  std::printf("%s\n", report.c_str());
  if (!args.report.empty()) WriteFileAtomically(args.report, report + "\n");
  return 0;
}

// The paper tables' change states: `service.alignment` and `service.change` of a server configuration.
match::ChangeStep ReadChangeStep(const std::string& server_config) {
  const service::ServiceOptions options = LoadOptionsFile<service::ServiceOptions>(server_config, "service");
  return {options.change_step.alignment, options.change_step.change};
}

struct MatchArgs {
  std::string dataset, split = "test", maps, server_config = "configs/server.yaml";
  std::vector<std::string> matchers;
  int max_episodes = 0;
  std::string markdown, csv;
};

int EvalMatch(const MatchArgs& args) {
  const match::ChangeStep step = ReadChangeStep(args.server_config);
  const sim::Dataset dataset(args.dataset);
  const match::MatchData data =
      match::LoadMatchData(dataset, sim::ParseSplit(args.split), ReadDetectionSet(args.maps), args.max_episodes, {});
  std::string markdown = "Matching (" + args.split + ", " + std::to_string(data.episodes.size()) + " episodes)\n\n" +
                         match::ReidAccumulator::MarkdownHeader(match::MatchingTableColumns());
  std::string joint = "\nJoint detection and re-identification\n\n" +
                      match::ReidAccumulator::MarkdownHeader(match::JointTableColumns());
  std::string csv = match::ReidAccumulator::CsvHeader();
  for (const std::string& spec : args.matchers) {
    std::string name = "GTmatch";
    match::ReidAccumulator result;
    if (spec == "gt-match") {
      result = match::EvaluateGroundTruthMatches(data, step);
    } else {
      const std::unique_ptr<match::Matcher> matcher = match::MakeMatcher(spec);
      name = matcher->name();
      result = match::EvaluateMatcher(*matcher, data, step);
    }
    std::printf("%s\n", result.BriefReport(name).c_str());
    markdown += result.MarkdownRow(name, match::MatchingTableColumns());
    joint += result.MarkdownRow(name, match::JointTableColumns());
    csv += result.CsvRows(name);
  }
  std::printf("%s%s\n", markdown.c_str(), joint.c_str());
  if (!args.markdown.empty()) WriteFileAtomically(args.markdown, markdown + joint);
  if (!args.csv.empty()) WriteFileAtomically(args.csv, csv);
  return 0;
}

struct TablesArgs {
  std::string dataset, split = "test", maps, gt_maps, models = "models", out = "runs/tables";
  std::string server_config = "configs/server.yaml";
  int max_episodes = 0;
};

// A model file of `dir`, which must exist.
std::string ModelFile(const std::string& dir, const std::string& name) {
  const std::string path = (std::filesystem::path(dir) / name).string();
  if (!std::filesystem::exists(path)) throw InputError(path + ": missing (train it with smnet-train matcher)");
  return path;
}

// The paper's tables on our data: Table 1 (rank@1, rank@5, mAP, Acc of every matcher and GTbox), Table 3
// (joint accuracy, precision, recall of 3D-SMNet, GTmatch and GTbox), the per-super-category table, the
// change-state and alignment figures, a long CSV of every number, and the matching PR curves.
int EvalTables(const TablesArgs& args) {
  namespace fs = std::filesystem;
  const match::ChangeStep step = ReadChangeStep(args.server_config);
  const sim::Dataset dataset(args.dataset);
  const sim::Split split = sim::ParseSplit(args.split);
  const match::MatchData data = match::LoadMatchData(dataset, split, ReadDetectionSet(args.maps), args.max_episodes, {});
  std::vector<std::pair<std::string, match::ReidAccumulator>> rows;
  const match::HungarianL2Matcher l2;
  rows.emplace_back(l2.name(), match::EvaluateMatcher(l2, data, step));
  const match::HungarianMahalanobisMatcher mahalanobis(match::MahalanobisMetric::Read(ModelFile(args.models, "mahalanobis.json")));
  rows.emplace_back(mahalanobis.name(), match::EvaluateMatcher(mahalanobis, data, step));
  std::vector<std::pair<std::string, std::vector<match::PrPoint>>> curves;
  std::vector<double> thresholds;
  for (int k = 0; k <= 19; ++k) thresholds.push_back(0.05 * k);
  std::unique_ptr<match::LearnedMatcher> smnet;
  for (const char* kind : {"h1l", "h2l", "h3l", "sinkhorn", "smnet"}) {
    const std::string file = std::string("matcher-") + kind + ".pt";
    if (std::string(kind) == "h2l" || std::string(kind) == "h3l") {
      if (!fs::exists(fs::path(args.models) / file)) continue;  // the appendix's deeper projections are optional
    }
    auto matcher = std::make_unique<match::LearnedMatcher>(ModelFile(args.models, file));
    rows.emplace_back(matcher->name(), match::EvaluateMatcher(*matcher, data, step));
    if (matcher->HasThreshold()) curves.emplace_back(matcher->name(), match::MatchingPrCurve(*matcher, data, thresholds));
    if (std::string(kind) == "smnet") smnet = std::move(matcher);
  }
  rows.emplace_back("GTmatch", match::EvaluateGroundTruthMatches(data, step));
  if (!args.gt_maps.empty()) {
    const match::MatchData gt = match::LoadMatchData(dataset, split, ReadDetectionSet(args.gt_maps), args.max_episodes, {});
    rows.emplace_back("GTbox", match::EvaluateMatcher(*smnet, gt, step));
  }

  using match::ReidColumn;
  using match::ReidGroup;
  using match::ReidMetric;
  const std::vector<ReidColumn> table1 = {{ReidMetric::kRank1, ReidGroup::kAll},
                                          {ReidMetric::kRank5, ReidGroup::kAll},
                                          {ReidMetric::kMeanAveragePrecision, ReidGroup::kAll},
                                          {ReidMetric::kMatchingAccuracy, ReidGroup::kAll}};
  const std::vector<ReidColumn> table3 = {{ReidMetric::kJointAccuracy, ReidGroup::kAll},
                                          {ReidMetric::kJointPrecision, ReidGroup::kAll},
                                          {ReidMetric::kJointRecall, ReidGroup::kAll}};
  std::vector<ReidColumn> states;
  for (int g = 0; g < match::kNumReidGroups; ++g) {
    states.push_back({ReidMetric::kStateAccuracy, static_cast<ReidGroup>(g)});
  }
  for (ReidMetric m : {ReidMetric::kAlignmentSuccess, ReidMetric::kYawErrorDeg, ReidMetric::kTranslationErrorM}) {
    states.push_back({m, ReidGroup::kAll});
  }
  const std::string title = " (" + args.split + " split, " + std::to_string(data.episodes.size()) +
                            " episodes, mean ± standard error over episodes)\n\n";
  // Which rows each table shows, as in the paper: the matchers and GTbox, or 3D-SMNet and the oracles.
  const auto matchers = [](const std::string& name) { return name != "GTmatch"; };
  const auto joint = [](const std::string& name) { return name == "3D-SMNet" || name == "GTmatch" || name == "GTbox"; };
  const auto every = [](const std::string&) { return true; };
  struct Table {
    std::string file, heading;
    std::vector<ReidColumn> columns;
    std::function<bool(const std::string&)> shows;
  };
  const std::vector<Table> tables = {
      {"table1.md", "Table 1: matching", table1, matchers},
      {"table3.md", "Table 3: joint detection and re-identification", table3, joint},
      {"supercategories.md", "Matching per super-category", match::MatchingTableColumns(), matchers},
      {"states.md", "Change states and tour alignment", states, every},
  };
  fs::create_directories(args.out);
  std::string csv = match::ReidAccumulator::CsvHeader();
  for (const auto& [name, result] : rows) csv += result.CsvRows(name);
  WriteFileAtomically((fs::path(args.out) / "all.csv").string(), csv);
  for (const Table& table : tables) {
    std::string text = "### " + table.heading + title + match::ReidAccumulator::MarkdownHeader(table.columns);
    for (const auto& [name, result] : rows) {
      if (table.shows(name)) text += result.MarkdownRow(name, table.columns);
    }
    WriteFileAtomically((fs::path(args.out) / table.file).string(), text);
    std::printf("%s\n", text.c_str());
  }
  if (!curves.empty()) match::WritePrCurvesPng((fs::path(args.out) / "matching_pr.png").string(), curves);
  spdlog::info("wrote the tables, all.csv and matching_pr.png to {}", args.out);
  return 0;
}

struct ChangesArgs {
  std::string dataset, split = "test", maps, server_config = "configs/server.yaml", out;
  int max_episodes = 0;
  std::string episode, report;
  // A folder of <episode id>.json reports (smnet watch --json) to score over the split instead of --maps.
  std::string reports;
  double min_agreement = 0.0;
  // Detections below this score are left out of the maps (a sweep of the object map's threshold).
  double min_score = 0.0;
  double candidate_min_score = 1.0;
};

// changes.md (the score's tables, then `extra`), changes.json and reliability.png, the diagram of the mean
// confidence and right share per confidence decile with reports, into the folder `out`.
void WriteChangeScore(const match::ChangeScore& score, const std::string& title, const std::string& extra,
                      const std::string& out) {
  std::filesystem::create_directories(out);
  const std::filesystem::path dir(out);
  WriteFileAtomically((dir / "changes.md").string(), score.Markdown(title) + extra);
  std::vector<std::pair<double, double>> reliability;
  for (size_t k = 0; k < score.confidence_counts().size(); ++k) {
    if (score.confidence_counts()[k] == 0) continue;
    const double n = static_cast<double>(score.confidence_counts()[k]);
    reliability.emplace_back(score.confidence_sums()[k] / n, static_cast<double>(score.confidence_right()[k]) / n);
  }
  match::WriteCurvesPng((dir / "reliability.png").string(),
                        {{"change step", reliability}, {"calibrated", {{0.0, 0.0}, {1.0, 1.0}}}}, "confidence",
                        "right share");
  WriteFileAtomically((dir / "changes.json").string(), score.Json() + "\n");
}

// One report against its episode, or every episode of a split through the server's change step
// (service::MatchTour on the tours' clouds and object maps, with the server configuration's matcher).
int EvalChanges(const ChangesArgs& args) {
  if (!args.report.empty()) {
    const match::ReportAgreement agreement = match::CompareReportWithTruth(
        proto::ChangeReportFromJson(ReadFileToString(args.report), args.report), sim::ReadEpisode(args.episode, false));
    std::cout << agreement.Table();
    return agreement.Fraction() >= args.min_agreement ? 0 : 1;
  }
  const sim::Dataset dataset(args.dataset);
  std::vector<sim::ManifestEntry> entries = dataset.Episodes(sim::ParseSplit(args.split));
  if (args.max_episodes > 0 && entries.size() > static_cast<size_t>(args.max_episodes)) {
    entries.resize(static_cast<size_t>(args.max_episodes));
  }
  match::ChangeScore score;
  if (!args.reports.empty()) {
    // The reports a server gave, as a user reads them: no change basis, only states, places and confidences.
    for (const sim::ManifestEntry& entry : entries) {
      const std::string path = (std::filesystem::path(args.reports) / (entry.id + ".json")).string();
      if (!std::filesystem::exists(path)) throw InputError(path + ": no report of episode " + entry.id);
      const match::ReportAgreement agreement = match::CompareReportWithTruth(
          proto::ChangeReportFromJson(ReadFileToString(path), path), dataset.Load(entry.id));
      spdlog::info("{}: {} of {} objects right, {} phantoms of {} reported", entry.id, agreement.num_agree(),
                   agreement.rows.size(), agreement.num_phantoms(), agreement.reported.size());
      score.Add(agreement);
    }
    const std::string title = "Server reports on " + args.split + " (" + std::to_string(score.episodes()) + " episodes)";
    std::printf("%s", score.Markdown(title).c_str());
    if (!args.out.empty()) WriteChangeScore(score, title, "", args.out);
    return score.Accuracy() >= args.min_agreement ? 0 : 1;
  }
  const service::ServiceOptions options = LoadOptionsFile<service::ServiceOptions>(args.server_config, "service");
  const std::unique_ptr<match::Matcher> matcher = match::MakeMatcher(options.matcher);
  const match::Reidentifier reidentify = [&](const std::vector<Detection>& a, const std::vector<Detection>& b) {
    return matcher->Match(a, b);
  };
  const DetectionSet maps = ReadDetectionSet(args.maps);
  std::map<std::string, const DetectionScene*> scenes;
  for (const DetectionScene& scene : maps.scenes) scenes[scene.id] = &scene;
  double step_seconds = 0.0;
  // Per basis of the change step and band of detection score (the server configuration's
  // change.confidence.score_edges): report objects and the right ones, the confidence each should carry.
  const match::ChangeConfidence& calibration = options.change_step.change.confidence;
  const size_t bands = calibration.score_edges.size() + 1;
  std::array<std::vector<int64_t>, match::kNumChangeBases> basis_total, basis_right;
  for (int k = 0; k < match::kNumChangeBases; ++k) {
    basis_total[static_cast<size_t>(k)].assign(bands, 0);
    basis_right[static_cast<size_t>(k)].assign(bands, 0);
  }
  for (const sim::ManifestEntry& entry : entries) {
    const auto a = scenes.find(entry.id + "/a"), b = scenes.find(entry.id + "/b");
    if (a == scenes.end() || b == scenes.end()) {
      throw InputError(args.maps + " lacks the tours of episode " + entry.id + ": run smnet-detect --dataset on its split");
    }
    const sim::Episode episode = dataset.Load(entry.id);
    const EnvId env(entry.id);
    auto confident = [&](const std::vector<Detection>& all) {
      std::vector<Detection> kept;
      for (const Detection& d : all) {
        if (d.score >= args.min_score) {
          kept.push_back(d);
        } else if (d.score >= args.candidate_min_score) {
          kept.push_back(d);
          kept.back().candidate = true;
        }
      }
      return kept;
    };
    ObjectMap map_a = service::MatchTour(nullptr, env, TourId("a"), confident(a->second->detections), maps.classes,
                                         reidentify, options.change_step, nullptr, nullptr, 0, 0)
                          .map;
    const auto start = std::chrono::steady_clock::now();
    const match::TourGeometryOptions& geometry = options.change_step.geometry;
    const match::TourGeometry geometry_a(episode.a.cloud, geometry, sim::TourViewsOf(episode, episode.a));
    const match::TourGeometry geometry_b(episode.b.cloud, geometry, sim::TourViewsOf(episode, episode.b));
    const service::MatchedTour matched = service::MatchTour(&map_a, env, TourId("b"), confident(b->second->detections),
                                                            maps.classes, reidentify, options.change_step,
                                                            &geometry_a, &geometry_b, map_a.objects.size(), 0);
    step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const match::ReportAgreement agreement = match::CompareReportWithTruth(matched.report, episode);
    spdlog::info("{}: {} of {} objects right, {} phantoms of {} reported", entry.id, agreement.num_agree(),
                 agreement.rows.size(), agreement.num_phantoms(), agreement.reported.size());
    spdlog::debug("{}", agreement.Table());
    score.Add(agreement);
    if (!args.out.empty()) {
      const std::filesystem::path reports = std::filesystem::path(args.out) / "reports";
      std::filesystem::create_directories(reports);
      WriteFileAtomically((reports / (entry.id + ".json")).string(), proto::ChangeReportToJson(matched.report) + "\n");
    }
    for (size_t j = 0; j < matched.bases.size(); ++j) {
      const size_t basis = static_cast<size_t>(matched.bases[j]), band = static_cast<size_t>(calibration.Band(matched.scores[j]));
      ++basis_total[basis][band];
      basis_right[basis][band] += agreement.reported[j].right ? 1 : 0;
    }
  }
  // A band with fewer reports than this gets its basis's share over all bands; a basis without any, 0.5.
  constexpr int64_t kMinBandReports = 15;
  std::string bases = "\n| basis | detection score | reported | right |\n|---|---|---|---|\n";
  std::string confidence = "confidence:  # service.change of configs/server.yaml, from " + args.split + "\n";
  char line[256];
  auto number = [](double x) {
    char text[32];
    std::snprintf(text, sizeof(text), "%g", x);
    return std::string(text);
  };
  std::string edges;
  for (const double e : calibration.score_edges) edges += (edges.empty() ? "" : ", ") + number(e);
  confidence += "  score_edges: [" + edges + "]\n";
  for (int k = 0; k < match::kNumChangeBases; ++k) {
    const size_t i = static_cast<size_t>(k);
    int64_t total = 0, right = 0;
    for (size_t band = 0; band < bands; ++band) {
      total += basis_total[i][band];
      right += basis_right[i][band];
    }
    const double share = total > 0 ? static_cast<double>(right) / static_cast<double>(total) : 0.5;
    std::string values;
    for (size_t band = 0; band < bands; ++band) {
      const int64_t n = basis_total[i][band];
      const double band_share = n > 0 ? static_cast<double>(basis_right[i][band]) / static_cast<double>(n) : share;
      const std::string from = band == 0 ? "0" : number(calibration.score_edges[band - 1]);
      const std::string to = band + 1 == bands ? "1" : number(calibration.score_edges[band]);
      std::snprintf(line, sizeof(line), "| %s | %s-%s | %lld | %.3f |\n", match::ChangeBasisName(static_cast<match::ChangeBasis>(k)),
                    from.c_str(), to.c_str(), static_cast<long long>(n), band_share);
      bases += line;
      std::snprintf(line, sizeof(line), "%s%.3f", values.empty() ? "" : ", ", n >= kMinBandReports ? band_share : share);
      values += line;
    }
    confidence += "  " + match::ChangeBasisKey(static_cast<match::ChangeBasis>(k)) + ": [" + values + "]\n";
  }
  const std::string title = "Change step on " + args.split + " (" + std::to_string(score.episodes()) + " episodes, " +
                            options.matcher + ")";
  std::printf("%s%s\n%s\nmean change step %.3f s per episode (geometry, alignment, evidence, matching)\n",
              score.Markdown(title).c_str(), bases.c_str(), confidence.c_str(),
              entries.empty() ? 0.0 : step_seconds / static_cast<double>(entries.size()));
  if (!args.out.empty()) {
    WriteChangeScore(score, title, bases, args.out);
    WriteFileAtomically((std::filesystem::path(args.out) / "confidence.yaml").string(), confidence);
  }
  return score.Accuracy() >= args.min_agreement ? 0 : 1;
}

}  // namespace
}  // namespace smnet::detect

int main(int argc, char** argv) {
  using namespace smnet::detect;
  CLI::App app{"smnet-eval: metrics of smnet's stages"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  DetectArgs args;
  CLI::App* cmd = app.add_subcommand("detect", "AP@0.25/0.5, mAP and OMQ of detections");
  cmd->add_option("--pred", args.pred, "smnet.detections JSON")->check(CLI::ExistingFile);
  cmd->add_option("--gt", args.gt, "smnet.boxes JSON")->check(CLI::ExistingFile);
  cmd->add_option("--dataset", args.dataset, "dataset directory")->check(CLI::ExistingDirectory);
  cmd->add_option("--split", args.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}));
  cmd->add_option("--model", args.model, "detector model file")->check(CLI::ExistingFile);
  cmd->add_option("--config", args.config, "detector options file")->check(CLI::ExistingFile);
  cmd->add_option("--section", args.section, "its section: val_detector (mAP protocol) or detector (product)");
  cmd->add_option("--categories", args.categories, "class catalog")->check(CLI::ExistingFile);
  cmd->add_option("--max-episodes", args.max_episodes, "score the first N episodes (0: all)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--save-pred", args.save_pred, "write the detections as JSON");
  cmd->add_option("--save-gt", args.save_gt, "write the ground truth as JSON");
  cmd->add_option("--report", args.report, "write the report to this file too");
  cmd->add_option("--threshold", args.threshold, "override the section's score_threshold")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--score-thresholds", args.score_thresholds,
                  "also score the predictions above each of these confidences (choosing the object map's threshold)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--variant", args.variant,
                  "score on a variant of each tour: key=value,... of spacing, tilt, yaw, floor, noise, outliers, seed "
                  "(metres, degrees; server/detect/tools/scan_variants.h)");
  cmd->add_flag("--per-class-proposals", args.per_class_proposals,
                "rank each prediction in every class at score x class probability (VoteNet's evaluation)");
  MatchArgs match_args;
  CLI::App* mcmd = app.add_subcommand("match", "rank@1/5, mAP, matching and joint accuracy of matchers");
  mcmd->add_option("--dataset", match_args.dataset, "dataset directory")->required()->check(CLI::ExistingDirectory);
  mcmd->add_option("--split", match_args.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}));
  mcmd->add_option("--maps", match_args.maps, "the split's object maps (smnet-detect --dataset)")->required()->check(CLI::ExistingFile);
  mcmd->add_option("--matcher", match_args.matchers, "h-l2, h-m=METRIC.json, gt-match (oracle) or a matcher model file (repeatable)")->required();
  mcmd->add_option("--max-episodes", match_args.max_episodes, "the first N episodes (0: all)")->check(CLI::NonNegativeNumber);
  mcmd->add_option("--markdown", match_args.markdown, "write the tables as Markdown");
  mcmd->add_option("--server-config", match_args.server_config, "alignment and change options: service section of this file")
      ->check(CLI::ExistingFile);
  mcmd->add_option("--csv", match_args.csv, "write every metric as CSV");

  TablesArgs tables;
  CLI::App* tcmd = app.add_subcommand("tables", "the paper's tables on our data, as Markdown, CSV and a PR-curve PNG");
  tcmd->add_option("--dataset", tables.dataset, "dataset directory")->required()->check(CLI::ExistingDirectory);
  tcmd->add_option("--split", tables.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}));
  tcmd->add_option("--maps", tables.maps, "the split's object maps (smnet-detect --dataset)")->required()->check(CLI::ExistingFile);
  tcmd->add_option("--gt-maps", tables.gt_maps, "its ground-truth-box maps (smnet-detect --dataset --gt-boxes), for GTbox")->check(CLI::ExistingFile);
  tcmd->add_option("--models", tables.models, "folder of mahalanobis.json and matcher-{h1l,sinkhorn,smnet}.pt (h2l, h3l optional)")->check(CLI::ExistingDirectory);
  tcmd->add_option("--out", tables.out, "output folder");
  tcmd->add_option("--server-config", tables.server_config, "alignment and change options: service section of this file")
      ->check(CLI::ExistingFile);
  tcmd->add_option("--max-episodes", tables.max_episodes, "the first N episodes (0: all)")->check(CLI::NonNegativeNumber);

  ChangesArgs changes;
  CLI::App* ccmd = app.add_subcommand(
      "changes", "object-level change accuracy: a split through the server's change step, or one report (smnet watch --json)");
  ccmd->add_option("--dataset", changes.dataset, "dataset directory")->check(CLI::ExistingDirectory);
  ccmd->add_option("--split", changes.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}));
  ccmd->add_option("--maps", changes.maps, "the split's object maps (smnet-detect --dataset)")->check(CLI::ExistingFile);
  ccmd->add_option("--server-config", changes.server_config, "the change step's options and matcher: service section")
      ->check(CLI::ExistingFile);
  ccmd->add_option("--max-episodes", changes.max_episodes, "the first N episodes (0: all)")->check(CLI::NonNegativeNumber);
  ccmd->add_option("--out", changes.out, "write changes.md, changes.json, reliability.png and (with --maps) reports/EPISODE_ID.json here");
  ccmd->add_option("--episode", changes.episode, "one episode directory (smnet-sim generate), with --report")->check(CLI::ExistingDirectory);
  ccmd->add_option("--report", changes.report, "smnet.change_report JSON of the episode's tours a then b")->check(CLI::ExistingFile);
  ccmd->add_option("--reports", changes.reports,
                   "with --dataset: a folder of EPISODE_ID.json reports (smnet watch --json) to score instead of --maps")
      ->check(CLI::ExistingDirectory);
  ccmd->add_option("--candidate-min-score", changes.candidate_min_score,
                   "detections below --min-score but at least this are candidates (DetectorOptions::candidate_min_score)")
      ->check(CLI::Range(0.0, 1.0));
  ccmd->add_option("--min-score", changes.min_score, "leave out detections below this score (sweeps the map's threshold)")
      ->check(CLI::Range(0.0, 1.0));
  ccmd->add_option("--min-agreement", changes.min_agreement, "exit 1 when fewer objects than this fraction are right")
      ->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);
  return smnet::RunTool("smnet-eval", log_level, [&] {
    if (ccmd->parsed()) {
      const bool one = !changes.report.empty() && !changes.episode.empty();
      const bool split = !changes.dataset.empty() && (changes.maps.empty() != changes.reports.empty());
      if (one == split) {
        throw smnet::InputError("smnet-eval changes: give --episode and --report, or --dataset and one of --maps and --reports");
      }
      return EvalChanges(changes);
    }
    if (cmd->parsed()) return EvalDetect(args);
    if (mcmd->parsed()) return EvalMatch(match_args);
    if (tcmd->parsed()) return EvalTables(tables);
    return 1;
  });
}
