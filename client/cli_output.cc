#include "client/cli_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/object_state.h"
#include "proto/message_json.h"

namespace smnet::client {
namespace {

using nlohmann::json;

// Columns padded to their widest cell, two spaces apart.
std::string RenderTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths(header.size());
  for (size_t c = 0; c < header.size(); ++c) widths[c] = header[c].size();
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  }
  std::ostringstream out;
  const auto line = [&](const std::vector<std::string>& cells) {
    std::string text;
    for (size_t c = 0; c < cells.size(); ++c) {
      text += cells[c];
      if (c + 1 < cells.size()) text += std::string(widths[c] - cells[c].size() + 2, ' ');
    }
    out << text << "\n";
  };
  line(header);
  for (const auto& row : rows) line(row);
  return out.str();
}

std::string Fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  return text;
}

std::string Centre(const Eigen::Vector3d& p) { return Fixed(p.x(), 2) + " " + Fixed(p.y(), 2) + " " + Fixed(p.z(), 2); }

// Local time of a stamp in nanoseconds since the Unix epoch, "2024-05-01 12:00:00"; "-" for 0.
std::string FormatTime(uint64_t stamp_ns) {
  if (stamp_ns == 0) return "-";
  const std::time_t seconds = static_cast<std::time_t>(stamp_ns / 1000000000ull);
  std::tm local{};
  localtime_r(&seconds, &local);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M:%S", &local);
  return text;
}

std::string FormatDuration(double seconds) {
  const int64_t s = static_cast<int64_t>(seconds);
  if (s < 60) return std::to_string(s) + " s";
  if (s < 3600) return std::to_string(s / 60) + " min";
  if (s < 86400) return std::to_string(s / 3600) + " h " + std::to_string(s / 60 % 60) + " min";
  return std::to_string(s / 86400) + " d " + std::to_string(s / 3600 % 24) + " h";
}

}  // namespace

std::string FormatReport(const proto::ChangeReport& report) {
  std::map<ObjectState, int> counts;
  for (const proto::ObjectChange& o : report.objects) ++counts[o.state];
  std::ostringstream out;
  out << report.environment << ": ";
  if (report.tour_a.empty()) {
    out << "first tour " << report.tour_b;
  } else {
    out << "tour " << report.tour_a << " -> " << report.tour_b;
    if (report.aligned) {
      out << ", aligned (yaw " << Fixed(report.b_from_a_yaw, 3) << " rad, translation "
          << Centre(report.b_from_a_translation) << " m)";
    } else {
      out << ", not aligned";
    }
  }
  out << ", " << FormatTime(report.stamp_ns) << "; " << report.objects.size() << " objects";
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    if (counts[state] > 0) out << ", " << counts[state] << " " << ObjectStateName(state);
  }
  out << "\n";
  if (report.objects.empty()) return out.str();
  std::vector<std::vector<std::string>> rows;
  for (const proto::ObjectChange& o : report.objects) {
    const bool matched = o.has_before && o.has_after;
    rows.push_back({std::to_string(o.uid), o.label, ObjectStateName(o.state),
                    o.has_before ? Centre(o.before.center) : "-", o.has_after ? Centre(o.after.center) : "-",
                    matched ? Fixed(o.displacement.norm(), 2) : "-", Fixed(o.confidence, 3)});
  }
  out << RenderTable({"uid", "label", "state", "before x y z (m)", "after x y z (m)", "moved (m)", "confidence"}, rows);
  return out.str();
}

std::string FormatLocations(const proto::ObjectQueryReply& reply) {
  if (reply.objects.empty()) return "no objects\n";
  std::vector<std::vector<std::string>> rows;
  for (const proto::ObjectLocation& o : reply.objects) {
    rows.push_back({std::to_string(o.uid), o.label, ObjectStateName(o.state),
                    Centre(o.now.center) + (o.present ? "" : " (gone)"), o.now_tour,
                    o.has_was ? Centre(o.was.center) : "-", o.has_was ? o.was_tour : "-",
                    o.changed_tour.empty() ? "-" : o.changed_tour, FormatTime(o.changed_ns)});
  }
  return RenderTable({"uid", "label", "state", "where x y z (m)", "seen in", "was x y z (m)", "was in", "changed in",
                      "changed at"},
                     rows);
}

std::string FormatSnapshot(const ServerSnapshot& snapshot) {
  std::ostringstream out;
  out << snapshot.alive_servers << (snapshot.alive_servers == 1 ? " server" : " servers") << " alive\n";
  const uint64_t now_ns = proto::NowNs();
  for (const proto::ServerHealth& h : snapshot.servers) {
    std::string models;
    for (const std::string& m : h.models) models += (models.empty() ? "" : ", ") + m;
    const std::string up =
        h.started_ns == 0 ? "-" : FormatDuration(h.started_ns < now_ns ? (now_ns - h.started_ns) * 1e-9 : 0.0);
    out << "  " << h.server_id << ": version " << h.version << ", up " << up << ", queue " << h.queue_depth
        << "/" << h.queue_capacity << ", " << h.environments.size() << " environments, models: "
        << (models.empty() ? "none" : models) << ", last health " << FormatTime(h.stamp_ns) << "\n";
  }
  if (snapshot.tours.empty()) {
    out << "no tours\n";
    return out.str();
  }
  std::vector<std::vector<std::string>> rows;
  for (const proto::TourStatus& s : snapshot.tours) {
    const bool working = s.state == proto::TourState::kDetecting || s.state == proto::TourState::kMatching;
    rows.push_back({s.environment, s.tour, proto::TourStateName(s.state),
                    working ? Fixed(100.0 * s.progress, 0) + "%" : "", std::to_string(s.chunks_received),
                    FormatTime(s.stamp_ns), s.reason});
  }
  out << RenderTable({"environment", "tour", "state", "progress", "chunks", "since", "reason"}, rows);
  return out.str();
}

std::string SnapshotToJson(const ServerSnapshot& snapshot) {
  json servers = json::array(), tours = json::array();
  for (const proto::ServerHealth& h : snapshot.servers) {
    servers.push_back(json{{"server_id", h.server_id},
                           {"version", h.version},
                           {"models", h.models},
                           {"queue_depth", h.queue_depth},
                           {"queue_capacity", h.queue_capacity},
                           {"environments", h.environments},
                           {"started_ns", h.started_ns},
                           {"stamp_ns", h.stamp_ns}});
  }
  for (const proto::TourStatus& s : snapshot.tours) tours.push_back(json::parse(proto::TourStatusToJson(s, -1)));
  return json{{"schema", "smnet.status"},
              {"version", 1},
              {"alive_servers", snapshot.alive_servers},
              {"servers", servers},
              {"tours", tours}}
      .dump(1);
}

void ProgressDisplay::Show(const std::string& label, std::optional<double> fraction, const std::string& detail) {
  const auto now = std::chrono::steady_clock::now();
  const bool changed = label != last_label_;
  if (changed) completed_ = false;
  const bool completes = fraction && *fraction >= 1.0 && !completed_;
  const double period_s = terminal_ ? 0.1 : 5.0;
  if (!changed && !completes && now - last_shown_ < std::chrono::duration<double>(period_s)) return;
  last_label_ = label;
  last_shown_ = now;
  completed_ = completed_ || completes;
  const double clamped = fraction ? std::clamp(*fraction, 0.0, 1.0) : 0.0;
  const int percent = static_cast<int>(std::floor(100.0 * clamped));
  if (!terminal_) {
    if (fraction) {
      spdlog::info("{} {}% {}", label, percent, detail);
    } else if (!detail.empty()) {
      spdlog::info("{} {}", label, detail);
    } else {
      spdlog::info("{}", label);
    }
    return;
  }
  if (changed) End();
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(std::round(kWidth * clamped));
  const std::string bar = fraction ? "[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] " +
                                         std::to_string(percent) + "% "
                                   : std::string();
  std::fprintf(stderr, "\r%-10s %s%s\033[K", label.c_str(), bar.c_str(), detail.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressDisplay::End() {
  if (!drawn_) return;
  std::fprintf(stderr, "\n");
  drawn_ = false;
}

}  // namespace smnet::client
