#include "server/detect/tools/episode_scenes.h"

#include <atomic>

#include <spdlog/spdlog.h>

#include "common/options.h"
#include "sim/worker_pool.h"
#include "sim/assets.h"

namespace smnet::detect {

std::vector<std::string> CatalogClassNames(const std::string& categories_yaml) {
  const auto catalog = LoadOptionsFile<sim::CategoryCatalogOptions>(categories_yaml, "catalog");
  std::vector<std::string> names;
  for (const sim::CategoryInfo& category : catalog.categories) names.push_back(category.name);
  return names;
}

std::vector<LabeledScene> EpisodeScenes(const sim::Episode& episode) {
  std::vector<LabeledScene> scenes(2);
  scenes[0].id = episode.id + "/a";
  scenes[1].id = episode.id + "/b";
  scenes[0].cloud = episode.a.cloud;
  scenes[1].cloud = episode.b.cloud;
  for (const sim::ObjectTruth& object : episode.objects) {
    // An object the tour never saw has no points to detect; it is neither a label nor a miss.
    if (object.in_a && object.observed_a) scenes[0].boxes.push_back({object.box_a, object.category});
    if (object.in_b && object.observed_b) scenes[1].boxes.push_back({object.box_b, object.category});
  }
  return scenes;
}

std::vector<LabeledScene> LoadSplitScenes(const sim::Dataset& dataset, sim::Split split, int max_episodes,
                                          bool load_clouds, int threads) {
  std::vector<sim::ManifestEntry> entries = dataset.Episodes(split);
  if (max_episodes > 0 && entries.size() > static_cast<size_t>(max_episodes)) entries.resize(static_cast<size_t>(max_episodes));
  std::vector<LabeledScene> scenes(2 * entries.size());
  std::atomic<size_t> done{0};
  WorkerPool pool(threads);
  pool.ParallelFor(entries.size(), [&](size_t i) {
    std::vector<LabeledScene> pair = EpisodeScenes(dataset.Load(entries[i].id, load_clouds));
    scenes[2 * i] = std::move(pair[0]);
    scenes[2 * i + 1] = std::move(pair[1]);
    const size_t n = ++done;
    if (n % 20 == 0 || n == entries.size()) {
      spdlog::info("loaded {}/{} {} episodes from {}", n, entries.size(), sim::SplitName(split), dataset.dir());
    }
  });
  return scenes;
}

TruthSet ToTruthSet(const std::vector<LabeledScene>& scenes, const std::vector<std::string>& class_names) {
  TruthSet truth;
  truth.classes = class_names;
  for (const LabeledScene& scene : scenes) {
    TruthScene out;
    out.id = scene.id;
    for (const LabeledBox& box : scene.boxes) out.boxes.push_back({box.box, box.label});
    truth.scenes.push_back(std::move(out));
  }
  return truth;
}

}  // namespace smnet::detect
