// The `smnet` command line as a user runs it: bad input and no server give a clear message and exit 2 in
// time; upload, query, report, watch and status work against the fake server of this process.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "client/change_picture.h"
#include "client/png_io.h"
#include "common/ply_io.h"
#include "proto/message_json.h"
#include "tests/client/client_testing.h"
#include "tests/client/fake_server.h"

extern char** environ;

namespace smnet::client {
namespace {

using testing::FakeServer;
using testing::FakeServerBehaviour;
using testing::TestBusOptions;
using testing::UniqueName;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

struct CliRun {
  // The exit status, or -1 when the command was killed for running past its time.
  int status = -1;
  std::string out;
  std::string err;
  double seconds = 0.0;
};

// Runs `smnet args...` with stdout and stderr captured, killing it after `timeout`.
CliRun RunSmnet(std::vector<std::string> args, std::chrono::seconds timeout = std::chrono::seconds(30)) {
  args.insert(args.begin(), SMNET_CLI);
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  int out_pipe[2], err_pipe[2];
  EXPECT_EQ(pipe2(out_pipe, O_CLOEXEC), 0);
  EXPECT_EQ(pipe2(err_pipe, O_CLOEXEC), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  const Clock::time_point start = Clock::now();
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0) << argv[0];
  posix_spawn_file_actions_destroy(&actions);
  close(out_pipe[1]);
  close(err_pipe[1]);
  CliRun run;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&run.out, &run.err};
  int open_pipes = 2;
  bool killed = false;
  while (open_pipes > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(start + timeout - Clock::now());
    if (left.count() <= 0) {
      kill(pid, SIGKILL);
      killed = true;
      break;
    }
    if (poll(fds, 2, static_cast<int>(left.count())) <= 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP))) continue;
      char buffer[4096];
      const ssize_t n = read(fds[i].fd, buffer, sizeof(buffer));
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<size_t>(n));
      } else {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_pipes;
      }
    }
  }
  for (const pollfd& fd : fds) {
    if (fd.fd >= 0) close(fd.fd);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  run.status = !killed && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

// --domain and --config of this test process's bus.
std::vector<std::string> BusArgs(double timeout_s) {
  return {"--domain", std::to_string(TestBusOptions().domain_id), "--config", TestBusOptions().config_file,
          "--timeout", std::to_string(timeout_s)};
}

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(CliTest, BadInputFailsWithAClearMessage) {
  const testing::ScratchDir dir("cli_bad");
  CliRun run = RunSmnet({"upload", "home", "t1", dir / "missing.ply"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("missing.ply: no such file"));
  std::ofstream(dir / "notes.txt") << "hello";
  run = RunSmnet({"upload", "home", "t1", dir / "notes.txt"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("not a .ply, .pcd or .drc file, an episode tour (EPISODE_DIR/a or EPISODE_DIR/b) or "
                                 "a folder of frames.json, TUM RGB-D or ScanNet frames"));
  run = RunSmnet({"upload", "my home", "t1", dir / "notes.txt"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("invalid environment id 'my home'"));
  run = RunSmnet({"query", "home", "chair", "--uid", "3"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("give exactly one of LABEL, --uid N or --since TOUR"));
  run = RunSmnet({"upload", "home"});
  EXPECT_NE(run.status, 0);
  EXPECT_THAT(run.err, HasSubstr("TOUR"));
}

TEST(CliTest, NoServerIsAClearMessageWithinTheTimeout) {
  const std::string domain = "no smnet server on DDS domain " + std::to_string(TestBusOptions().domain_id) +
                             " (configs/cyclonedds.xml) answered within ";
  CliRun run = RunSmnet(Concat({"query", "home", "chair"}, BusArgs(3.0)), std::chrono::seconds(20));
  EXPECT_EQ(run.status, 2) << run.err;
  EXPECT_THAT(run.err, HasSubstr(domain + "3 s"));
  EXPECT_LT(run.seconds, 15.0);
  run = RunSmnet(Concat({"status"}, BusArgs(1.0)), std::chrono::seconds(20));
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr(domain + "1 s"));
  const testing::ScratchDir dir("cli_no_server");
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(1, 2, 3), Rgb(1, 2, 3));
  WritePly(dir / "tour.ply", cloud);
  run = RunSmnet(Concat({"upload", "home", "t1", dir / "tour.ply"}, BusArgs(1.0)), std::chrono::seconds(20));
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr(domain + "1 s"));
}

class CliServerTest : public ::testing::Test {
 protected:
  CliServerTest() {
    behaviour_.tour_a = "monday";
    behaviour_.objects.push_back(
        testing::MakeChange(4, "chair", ObjectState::kMoved, {2.0, 0.0, 0.5}, {2.0, 1.5, 0.5}));
    behaviour_.objects.push_back(testing::MakeChange(5, "bed", ObjectState::kAdded, {}, {3.0, -1.0, 0.5}));
  }

  // A short walk: three frames looking along +x, 0.3 m apart.
  std::string WriteWalk(const testing::ScratchDir& dir) {
    const PinholeCamera camera{16, 12, 8.0, 8.0, 7.5, 5.5};
    std::vector<RgbdFrame> frames;
    std::vector<Rigid3d> poses;
    for (int i = 0; i < 3; ++i) {
      frames.push_back(testing::FlatFrame(camera, 2500));
      poses.push_back(testing::LookingAlongX(Eigen::Vector3d(0.3 * i, 0.0, 1.0)));
    }
    testing::WriteFramesFolder(dir / "walk", camera, frames, poses);
    return dir / "walk";
  }

  proto::Bus bus_{TestBusOptions()};
  FakeServerBehaviour behaviour_;
  const std::string env_ = UniqueName("flat");
};

TEST_F(CliServerTest, UploadsAFramesFolderAndPrintsTheReport) {
  const testing::ScratchDir dir("cli_upload");
  const std::string walk = WriteWalk(dir);
  FakeServer server(bus_, behaviour_);
  const CliRun run = RunSmnet(Concat({"upload", env_, "tuesday", walk}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr(env_ + ": tour monday -> tuesday"));
  EXPECT_THAT(run.out, HasSubstr("2 objects, 1 moved, 1 added"));
  EXPECT_THAT(run.out, HasSubstr("chair"));
  EXPECT_THAT(run.err, HasSubstr("done; 1 chunks"));
  ASSERT_EQ(server.Commits().size(), 1u);
  EXPECT_EQ(server.Commits()[0].tour, "tuesday");
  EXPECT_GT(server.Commits()[0].point_count, 100u);
}

TEST_F(CliServerTest, QueryPrintsTheServersErrorText) {
  FakeServer server(bus_, behaviour_, [](FakeServer& fake, const proto::ObjectQuery& query) {
    proto::ObjectQueryReply reply;
    reply.client = query.client;
    reply.correlation_id = query.correlation_id;
    reply.ok = query.environment != "nowhere";
    if (!reply.ok) reply.error = "unknown environment 'nowhere'";
    proto::ObjectLocation chair;
    chair.uid = 4;
    chair.label = query.label;
    chair.state = ObjectState::kMoved;
    chair.now = testing::UnitBox(Eigen::Vector3d(2.0, 1.5, 0.5));
    chair.now_tour = "tuesday";
    chair.has_was = true;
    chair.was = testing::UnitBox(Eigen::Vector3d(2.0, 0.0, 0.5));
    chair.was_tour = "monday";
    chair.changed_tour = "tuesday";
    if (reply.ok) reply.objects.push_back(chair);
    fake.Reply(reply);
  });
  CliRun run = RunSmnet(Concat({"query", "nowhere", "chair"}, BusArgs(10.0)));
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("smnet: unknown environment 'nowhere'"));
  run = RunSmnet(Concat({"query", env_, "chair"}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("2.00 1.50 0.50"));
  EXPECT_THAT(run.out, HasSubstr("monday"));
}

TEST_F(CliServerTest, PrintsUnobservedObjectsInReportsAndQueries) {
  const testing::ScratchDir dir("cli_unobserved");
  const std::string walk = WriteWalk(dir);
  proto::ObjectChange lamp = testing::MakeChange(6, "lamp", ObjectState::kUnobserved, {4.0, 2.0, 0.5}, {});
  lamp.has_after = false;
  behaviour_.objects.push_back(lamp);
  FakeServer server(bus_, behaviour_, [](FakeServer& fake, const proto::ObjectQuery& query) {
    proto::ObjectQueryReply reply;
    reply.client = query.client;
    reply.correlation_id = query.correlation_id;
    reply.ok = true;
    proto::ObjectLocation where;
    where.uid = 6;
    where.label = "lamp";
    where.state = ObjectState::kUnobserved;
    where.present = true;
    where.now = testing::UnitBox(Eigen::Vector3d(4.0, 2.0, 0.5));
    where.now_tour = "monday";
    where.changed_tour = "tuesday";
    reply.objects.push_back(where);
    fake.Reply(reply);
  });
  CliRun run = RunSmnet(Concat({"upload", env_, "tuesday", walk}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("3 objects, 1 moved, 1 added, 1 unobserved"));
  EXPECT_THAT(run.out, ::testing::ContainsRegex("6 +lamp +unobserved +4\\.00 2\\.00 0\\.50 +- "));
  run = RunSmnet(Concat({"query", env_, "lamp"}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("unobserved"));
  EXPECT_THAT(run.out, HasSubstr("4.00 2.00 0.50"));
  EXPECT_THAT(run.out, ::testing::Not(HasSubstr("(gone)")));
}

TEST_F(CliServerTest, ReportWatchAndStatusReadWhatTheServerPublished) {
  const testing::ScratchDir dir("cli_report");
  const std::string walk = WriteWalk(dir);
  FakeServer server(bus_, behaviour_);
  proto::ChangeReport report;
  report.environment = env_;
  report.tour_a = "monday";
  report.tour_b = "tuesday";
  report.objects = behaviour_.objects;
  server.Report(report);
  proto::ServerHealth health;
  health.server_id = UniqueName("smnet-server");
  health.version = "0.1.0";
  server.Health(health);
  proto::TourStatus status;
  status.environment = env_;
  status.tour = "tuesday";
  status.state = proto::TourState::kDone;
  server.Status(status);

  CliRun run = RunSmnet(Concat({"report", env_, "--png", dir / "changes.png", "--points", walk}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  const RgbImage picture = ReadRgbPng(dir / "changes.png");
  size_t moved = 0, added = 0, grey = 0;
  for (int y = 0; y < picture.height; ++y) {
    for (int x = 0; x < picture.width; ++x) {
      const Rgb c = picture.At(x, y);
      moved += c == StateColor(ObjectState::kMoved);
      added += c == StateColor(ObjectState::kAdded);
      grey += c[0] == c[1] && c[1] == c[2] && c[0] < 255;
    }
  }
  EXPECT_GT(moved, 100u);
  EXPECT_GT(added, 100u);
  // Seen from above, the walk is 3 frames of 16 columns, some under the boxes.
  EXPECT_GT(grey, 30u);
  run = RunSmnet(Concat({"report", UniqueName("empty"), "--png", dir / "none.png"}, BusArgs(10.0)));
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("the server has no done tour of it"));

  run = RunSmnet(Concat({"watch", env_, "--json", "--count", "1"}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  const proto::ChangeReport watched = proto::ChangeReportFromJson(run.out, "watch output");
  EXPECT_EQ(watched.tour_b, "tuesday");
  EXPECT_EQ(watched.objects.size(), 2u);

  run = RunSmnet(Concat({"status"}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("1 server alive"));
  EXPECT_THAT(run.out, HasSubstr(health.server_id + ": version 0.1.0"));
  EXPECT_THAT(run.out, HasSubstr(env_));
  run = RunSmnet(Concat({"status", "--json"}, BusArgs(10.0)));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("\"schema\": \"smnet.status\""));
  EXPECT_THAT(run.out, HasSubstr("\"state\": \"done\""));
}

}  // namespace
}  // namespace smnet::client
