// smnet-sim: generates paired-tour episodes, draws them from above, and summarises datasets.
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <array>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "common/logging.h"
#include "common/options.h"
#include "sim/worker_pool.h"
#include "sim/episode.h"
#include "sim/episode_io.h"
#include "sim/furniture_catalog.h"
#include "sim/sampling.h"
#include "sim/topdown.h"

namespace smnet::sim {
namespace {

namespace fs = std::filesystem;

// The seed of episode `index` of `split` in a dataset seeded with `seed`, so every episode is
// reproducible alone and splits never share a seed.
uint64_t EpisodeSeed(uint64_t seed, Split split, int index) {
  return Mix64(seed + 0x9E3779B97F4A7C15ull * (static_cast<uint64_t>(split) * 1000003ull + index));
}

std::string EpisodeId(Split split, int index) {
  char id[32];
  std::snprintf(id, sizeof(id), "%s-%05d", SplitName(split), index);
  return id;
}

std::string FormatSeconds(double seconds) {
  const int s = static_cast<int>(std::round(seconds));
  char text[32];
  std::snprintf(text, sizeof(text), "%dm%02ds", s / 60, s % 60);
  return text;
}

// A progress bar on stderr: one line redrawn twice a second on a terminal, a new line every
// 30 s when stderr goes to a log file.
class ProgressBar {
 public:
  ProgressBar(std::string what, int total)
      : what_(std::move(what)), total_(total), start_(Clock::now()), terminal_(isatty(fileno(stderr)) != 0) {
    thread_ = std::thread([this] {
      std::unique_lock<std::mutex> lock(mutex_);
      const auto period = terminal_ ? std::chrono::milliseconds(500) : std::chrono::milliseconds(30000);
      while (!stop_) {
        Draw();
        wake_.wait_for(lock, period);
      }
      Draw();
      if (terminal_) std::fprintf(stderr, "\n");
    });
  }
  ~ProgressBar() { Stop(); }

  // Adds `delta` to the fraction of the work done, in episodes.
  void Advance(double delta) {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ += delta;
  }
  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  using Clock = std::chrono::steady_clock;
  void Draw() const {
    const double fraction = total_ > 0 ? std::min(1.0, done_ / total_) : 1.0;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const int filled = static_cast<int>(fraction * 30);
    std::string bar(filled, '#');
    bar.resize(30, '.');
    const std::string eta = fraction > 0.0 ? FormatSeconds(elapsed / fraction - elapsed) : "?";
    std::fprintf(stderr, "%s%s [%s] %5.1f%%  %d/%d  elapsed %s  eta %s %s", terminal_ ? "\r" : "", what_.c_str(),
                 bar.c_str(), 100 * fraction, static_cast<int>(done_ + 1e-9), total_, FormatSeconds(elapsed).c_str(),
                 eta.c_str(), terminal_ ? "" : "\n");
    std::fflush(stderr);
  }

  std::string what_;
  int total_;
  Clock::time_point start_;
  bool terminal_;
  double done_ = 0.0;
  bool stop_ = false;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::thread thread_;
};

struct GenerateArgs {
  std::string split = "train";
  int episodes = 10;
  int first = 0;
  uint64_t seed = 0;
  std::string out;
  bool frames = false;
  std::string preset = "small";
  std::string config = "configs/sim.yaml";
  std::string categories = "configs/categories.yaml";
  std::vector<std::string> furniture_catalogs;
  int threads = 0;
  std::string capture = "ideal";
  std::string environment_mesh;
  std::string up_axis = "z";
  double scale = 1.0;
};

int Generate(const GenerateArgs& args) {
  const Split split = ParseSplit(args.split);
  EpisodeOptions options = LoadEpisodeOptions(args.config, args.preset, args.capture);
  options.keep_frames = args.frames;
  options.environment_mesh = args.environment_mesh;
  options.environment_up_axis = args.up_axis;
  options.environment_scale = args.scale;
  options.Check();
  auto catalog_options = LoadOptionsFile<CategoryCatalogOptions>(args.categories, "catalog");
  if (!args.furniture_catalogs.empty()) catalog_options.furniture_catalogs = args.furniture_catalogs;
  const AssetLibrary assets(catalog_options);
  fs::create_directories(args.out);

  // Episodes already on disk with the same seed are kept, so a stopped run resumes where it was.
  DatasetManifest manifest;
  if (fs::exists(fs::path(args.out) / "manifest.json")) {
    manifest = ReadManifest(args.out);
    if (manifest.preset != args.preset || manifest.seed != args.seed) {
      throw InputError(args.out + ": holds a dataset of preset '" + manifest.preset + "' seed " +
                       std::to_string(manifest.seed) + "; use another --out or the same --preset and --seed");
    }
  }
  manifest.preset = args.preset;
  manifest.seed = args.seed;
  std::vector<ManifestEntry> todo;
  std::map<std::string, ManifestEntry> entries;
  for (const ManifestEntry& e : manifest.episodes) entries[e.id] = e;
  int skipped = 0;
  for (int i = args.first; i < args.first + args.episodes; ++i) {
    const ManifestEntry entry{EpisodeId(split, i), split, EpisodeSeed(args.seed, split, i)};
    const auto known = entries.find(entry.id);
    if (known != entries.end() && known->second.seed == entry.seed &&
        fs::exists(fs::path(args.out) / entry.id / "episode.json")) {
      ++skipped;
      continue;
    }
    todo.push_back(entry);
  }
  if (skipped > 0) spdlog::info("{} episodes already generated, {} to go", skipped, todo.size());

  WorkerPool pool(args.threads);
  ProgressBar bar("generate " + args.split, static_cast<int>(todo.size()));
  std::mutex manifest_mutex;
  std::atomic<int> failures{0};
  const auto start = std::chrono::steady_clock::now();
  pool.ParallelFor(todo.size(), [&](size_t k) {
    const ManifestEntry& entry = todo[k];
    double reported = 0.0;
    try {
      Episode episode = GenerateEpisode(options, assets, split, entry.seed, entry.id, [&](double fraction) {
        bar.Advance(fraction - reported);
        reported = fraction;
      });
      episode.preset = args.preset;
      WriteEpisode(episode, (fs::path(args.out) / entry.id).string());
      std::lock_guard<std::mutex> lock(manifest_mutex);
      entries[entry.id] = entry;
      manifest.episodes.clear();
      for (const auto& [id, e] : entries) manifest.episodes.push_back(e);
      WriteManifest(manifest, args.out);
    } catch (const std::exception& e) {
      ++failures;
      spdlog::error("{} (seed {}): {}", entry.id, entry.seed, e.what());
    }
    bar.Advance(1.0 - reported);
  });
  bar.Stop();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("generated {} episodes of preset {} in {:.1f} s ({:.1f} s per episode on {} threads) into {}",
               todo.size() - failures, args.preset, seconds, todo.empty() ? 0.0 : seconds / todo.size(),
               pool.num_threads(), args.out);
  return failures > 0 ? 1 : 0;
}

// Mean and standard deviation of a list, for the stats table.
struct Summary {
  double sum = 0.0, sum_sq = 0.0, min = INFINITY, max = -INFINITY;
  int n = 0;
  void Add(double v) {
    sum += v;
    sum_sq += v * v;
    min = std::min(min, v);
    max = std::max(max, v);
    ++n;
  }
  std::string Format(const char* unit) const {
    if (n == 0) return "-";
    const double mean = sum / n;
    const double sd = std::sqrt(std::max(0.0, sum_sq / n - mean * mean));
    char text[128];
    std::snprintf(text, sizeof(text), "%.1f +- %.1f %s (min %.0f, max %.0f)", mean, sd, unit, min, max);
    return text;
  }
};

int Stats(const std::string& dir) {
  const Dataset dataset(dir);
  std::printf("dataset %s: preset %s, seed %llu\n", dir.c_str(), dataset.manifest().preset.c_str(),
              static_cast<unsigned long long>(dataset.manifest().seed));
  std::printf("%-6s %9s %-40s %-18s %-22s %-44s %-38s %-36s\n", "split", "episodes", "objects / episode (A u B)",
              "observed", "place seen by other", "points / layout", "steps / tour", "floor area");
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
    const auto entries = dataset.Episodes(split);
    if (entries.empty()) continue;
    Summary objects, points, steps, area;
    int seen = 0, total = 0;
    // Presences whose place the other tour saw, among those of episodes that carry the flags.
    int place_seen = 0, place_total = 0;
    for (const ManifestEntry& entry : entries) {
      const Episode episode = dataset.Load(entry.id, /*load_clouds=*/false);
      objects.Add(static_cast<double>(episode.objects.size()));
      for (const ObjectTruth& o : episode.objects) {
        for (int layout = 0; layout < 2; ++layout) {
          const bool present = layout == 0 ? o.in_a : o.in_b;
          if (!present) continue;
          ++total;
          seen += (layout == 0 ? o.observed_a : o.observed_b) ? 1 : 0;
          if (!o.has_place_seen) continue;
          ++place_total;
          place_seen += (layout == 0 ? o.place_seen_in_b : o.place_seen_in_a) ? 1 : 0;
        }
      }
      // The tours' point counts are stored in episode.json, so stats need not decode clouds.
      points.Add(static_cast<double>(episode.a.num_points));
      points.Add(static_cast<double>(episode.b.num_points));
      steps.Add(static_cast<double>(episode.a.agent.size()));
      steps.Add(static_cast<double>(episode.b.agent.size()));
      area.Add(episode.floor_area_m2);
    }
    char observed[64];
    std::snprintf(observed, sizeof(observed), "%.1f%% of %d", total ? 100.0 * seen / total : 0.0, total);
    char place[64] = "-";
    if (place_total > 0) {
      std::snprintf(place, sizeof(place), "%.1f%% of %d", 100.0 * place_seen / place_total, place_total);
    }
    std::printf("%-6s %9zu %-40s %-18s %-22s %-44s %-38s %-36s\n", SplitName(split), entries.size(),
                objects.Format("").c_str(), observed, place, points.Format("").c_str(), steps.Format("").c_str(),
                area.Format("m2").c_str());
  }
  return 0;
}

struct AssetsArgs {
  std::string out;
  std::string categories = "configs/categories.yaml";
  std::vector<std::string> furniture_catalogs = {
      "/usr/share/sweethome3d/furniture/BlendSwap-CC-0.sh3f", "/usr/share/sweethome3d/furniture/BlendSwap-CC-BY.sh3f",
      "/usr/share/sweethome3d/furniture/KatorLegaz.sh3f", "/usr/share/sweethome3d/furniture/Reallusion.sh3f",
      "/usr/share/sweethome3d/furniture/Scopia.sh3f"};
  bool measure = false;
};

// A Markdown table cell: pipes escaped, line breaks as spaces.
std::string Cell(std::string text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += "\\|";
    else out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out;
}

// Writes the attribution list of every catalogue model the furniture table maps, with its split.
int Assets(const AssetsArgs& args) {
  const auto options = LoadOptionsFile<CategoryCatalogOptions>(args.categories, "catalog");
  const auto table = LoadOptionsFile<FurnitureTableOptions>(options.furniture_table, "furniture");
  std::vector<std::unique_ptr<FurnitureCatalog>> catalogs;
  std::vector<FurnitureEntry> entries;
  for (const std::string& path : args.furniture_catalogs) {
    catalogs.push_back(std::make_unique<FurnitureCatalog>(path));
    entries.insert(entries.end(), catalogs.back()->entries().begin(), catalogs.back()->entries().end());
  }
  const auto splits =
      SplitFurnitureModels(entries, table, options.furniture_val_fraction, options.furniture_test_fraction);
  // Used models, each once, by class or role (classes first, in table order) then name.
  std::vector<std::string> targets = table.classes;
  targets.insert(targets.end(), table.roles.begin(), table.roles.end());
  std::map<std::string, std::array<int, 3>> counts;
  std::vector<std::pair<int, const FurnitureEntry*>> used;
  std::set<std::string> listed;
  for (const FurnitureEntry& entry : entries) {
    const std::string target = table.Map(entry);
    if (target.empty() || !listed.insert(ModelKey(entry)).second) continue;
    const int rank = static_cast<int>(std::find(targets.begin(), targets.end(), target) - targets.begin());
    used.emplace_back(rank, &entry);
    ++counts[target][static_cast<int>(splits.at(ModelKey(entry)))];
  }
  std::stable_sort(used.begin(), used.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : a.second->name < b.second->name;
  });

  std::ostringstream md;
  md << "# Furniture models\n\n"
     << "Every Sweet Home 3D catalogue model that `configs/furniture.yaml` maps to a target class or a static-furniture "
     << "role, with its licence and the split it belongs to (sim/furniture_catalog.h). The catalogues are the Debian "
     << "package `sweethome3d-furniture` (/usr/share/sweethome3d/furniture; licences in "
     << "/usr/share/doc/sweethome3d-furniture/copyright). Generated by `smnet-sim assets --out docs/assets.md`; "
     << "do not edit by hand.\n\n"
     << "Episodes use the models of the target classes when `furniture_catalogs` is set in the `catalog` options, "
     << "and the models of the static-furniture roles as the rooms' furniture and clutter (by room kind; "
     << "`catalog_furniture_fraction` and `catalog_clutter_fraction` in configs/sim.yaml); splits are by model "
     << "file, so no test model is in a training episode.\n\n"
     << "## Catalogues\n\n| Catalogue | Entries | Used | Licence |\n|---|---|---|---|\n";
  for (const auto& catalog : catalogs) {
    const int n = static_cast<int>(std::count_if(used.begin(), used.end(), [&](const auto& u) {
      return u.second->catalog == catalog->file_name();
    }));
    md << "| " << catalog->file_name() << " | " << catalog->entries().size() << " | " << n << " | "
       << Cell(catalog->entries().empty() ? "" : catalog->entries().front().license) << " |\n";
  }
  md << "\n## Models per class or role and split\n\n| Class / role | Kind | Train | Val | Test |\n|---|---|---|---|---|\n";
  for (const std::string& target : targets) {
    const auto& c = counts[target];
    md << "| " << target << " | " << (table.IsClass(target) ? "target class" : "static furniture") << " | " << c[0]
       << " | " << c[1] << " | " << c[2] << " |\n";
  }
  md << "\n## Models\n\n| Name | Catalogue | Creator | Licence | Split | Class / role | Model file |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const auto& [rank, entry] : used) {
    md << "| " << Cell(entry->name) << " | " << entry->catalog << " | " << Cell(entry->creator) << " | "
       << Cell(entry->license) << " | " << SplitName(splits.at(ModelKey(*entry))) << " | " << targets[rank] << " | "
       << Cell(entry->model) << " |\n";
  }
  WriteFileAtomically(args.out, md.str());
  spdlog::info("wrote {} ({} models)", args.out, used.size());
  for (const std::string& target : table.classes) {
    const auto& c = counts[target];
    spdlog::info("{}: train {}, val {}, test {}", target, c[0], c[1], c[2]);
  }

  if (args.measure) {
    // Triangles and load time of every used model (after the triangle cap), per class or role.
    const FurnitureModelOptions model_options{options.furniture_max_triangles, options.furniture_max_texture_size};
    std::map<std::string, Summary> triangles, milliseconds;
    const auto start = std::chrono::steady_clock::now();
    for (const auto& [rank, entry] : used) {
      const std::string& catalog_name = entry->catalog;  // a lambda cannot capture a structured binding in C++17
      const FurnitureCatalog& catalog = **std::find_if(catalogs.begin(), catalogs.end(), [&](const auto& c) {
        return c->file_name() == catalog_name;
      });
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const TriangleMesh mesh = catalog.LoadModel(*entry, model_options);
        milliseconds[targets[rank]].Add(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        triangles[targets[rank]].Add(static_cast<double>(mesh.num_triangles()));
      } catch (const InputError& e) {
        spdlog::warn("{}", e.what());
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%-14s %-44s %-36s\n", "class / role", "triangles", "load time");
    for (const std::string& target : targets) {
      if (!triangles.count(target)) continue;
      std::printf("%-14s %-44s %-36s\n", target.c_str(), triangles[target].Format("").c_str(),
                  milliseconds[target].Format("ms").c_str());
    }
    std::printf("%zu models loaded in %.1f s\n", used.size(), seconds);
    for (const auto& catalog : catalogs) {
      const auto t0 = std::chrono::steady_clock::now();
      const size_t loaded = LoadAllModels(*catalog, model_options).size();
      std::printf("whole catalogue %s: %zu of %zu models in %.1f s\n", catalog->file_name().c_str(), loaded,
                  catalog->entries().size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  return 0;
}

}  // namespace
}  // namespace smnet::sim

int main(int argc, char** argv) {
  using namespace smnet::sim;
  CLI::App app("smnet-sim: paired-tour episodes for multi-object re-identification (3D-SMNet, section 3)");
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off");

  GenerateArgs gen;
  CLI::App* generate = app.add_subcommand("generate", "generate episodes into a dataset directory (resumable)");
  generate->add_option("--split", gen.split, "train, val or test")->capture_default_str();
  generate->add_option("--episodes", gen.episodes, "number of episodes")->check(CLI::Range(1, 100000))->capture_default_str();
  generate->add_option("--first", gen.first, "index of the first episode")->check(CLI::Range(0, 10000000));
  generate->add_option("--seed", gen.seed, "dataset seed; each episode's seed derives from it")->required();
  generate->add_option("--out", gen.out, "dataset directory")->required();
  generate->add_flag("--frames", gen.frames, "also store the RGB-D frames (16-bit depth PNG, colour PNG)");
  generate->add_option("--preset", gen.preset, "environment preset in the config: small, medium, homes or paper")
      ->capture_default_str();
  generate->add_option("--config", gen.config, "generator options")->capture_default_str();
  generate->add_option("--categories", gen.categories, "object classes")->capture_default_str();
  generate->add_option("--capture", gen.capture,
                       "ideal, or a capture_<name> section of the config: noisy, realistic (sensor and tracking "
                       "imperfections), reconstructed (realistic, then fused into a TSDF mesh's vertices)");
  generate->add_option("--environment-mesh", gen.environment_mesh,
                       "use this mesh (OBJ, PLY, glTF) as the environment instead of a procedural one")
      ->check(CLI::ExistingFile);
  generate->add_option("--up-axis", gen.up_axis, "up axis of --environment-mesh: y or z")
      ->check(CLI::IsMember({"y", "z"}))
      ->capture_default_str();
  generate->add_option("--scale", gen.scale, "metres per unit of --environment-mesh")->capture_default_str();
  generate->add_option("--furniture-catalog", gen.furniture_catalogs,
                       "a Sweet Home 3D catalogue (.sh3f) whose models replace procedural ones (repeatable; "
                       "overrides the categories file's furniture_catalogs)")
      ->check(CLI::ExistingFile);
  generate->add_option("--threads", gen.threads, "episodes in parallel; 0 uses every core")->check(CLI::Range(0, 256));

  std::string episode_dir, png;
  TopdownOptions topdown_options;
  CLI::App* topdown = app.add_subcommand("topdown", "draw both layouts of an episode from above");
  topdown->add_option("episode", episode_dir, "episode directory")->required();
  topdown->add_option("--out", png, "PNG to write")->required();
  topdown->add_option("--pixels-per-metre", topdown_options.pixels_per_metre)->capture_default_str();

  std::string dataset_dir;
  CLI::App* stats = app.add_subcommand("stats", "summarise a dataset as the paper does");
  stats->add_option("dataset", dataset_dir, "dataset directory")->required();

  AssetsArgs assets_args;
  CLI::App* assets = app.add_subcommand("assets", "write the attribution list of the furniture models (Markdown)");
  assets->add_option("--out", assets_args.out, "Markdown file to write, e.g. docs/assets.md")->required();
  assets->add_option("--categories", assets_args.categories, "object classes and furniture options")
      ->capture_default_str();
  assets->add_option("--furniture-catalog", assets_args.furniture_catalogs, "Sweet Home 3D catalogues (repeatable)")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  assets->add_flag("--measure", assets_args.measure, "also load every model and print triangles and load times");

  CLI11_PARSE(app, argc, argv);
  return smnet::RunTool("smnet-sim", log_level, [&] {
    if (generate->parsed()) return Generate(gen);
    if (topdown->parsed()) {
      WriteTopdownPng(ReadEpisode(episode_dir), png, topdown_options);
      spdlog::info("wrote {}", png);
      return 0;
    }
    if (stats->parsed()) return Stats(dataset_dir);
    if (assets->parsed()) return Assets(assets_args);
    return 0;
  });
}
