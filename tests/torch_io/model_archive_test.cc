// The LibTorch file layer: a header and entries survive a file round trip, and every bad file or entry is an
// InputError that names the file and what is wrong.
#include "server/torch_io/model_archive.h"

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet::torch_io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

class ModelArchiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("model_archive_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A file with the header (kind "smnet.test", version 2) and one entry of each kind.
  std::string WriteTestFile(const std::string& name) const {
    torch::serialize::OutputArchive archive, nested;
    WriteHeader("smnet.test", 2, &archive);
    archive.write("text", c10::IValue(std::string("hello")));
    archive.write("count", c10::IValue(int64_t{7}));
    archive.write("seconds", c10::IValue(1.5));
    nested.write("inner", c10::IValue(int64_t{3}));
    archive.write("nested", nested);
    const std::string path = (dir_ / name).string();
    SaveArchive(archive, path);
    return path;
  }

  fs::path dir_;
};

TEST_F(ModelArchiveTest, EntriesRoundTripThroughAFile) {
  torch::serialize::InputArchive archive, nested;
  const std::string path = WriteTestFile("good.pt");
  LoadArchive(path, &archive);
  CheckHeader(&archive, "smnet.test", 2, "test model", path);
  EXPECT_EQ(ReadString(&archive, "text", "test model", path), "hello");
  EXPECT_EQ(ReadInt(&archive, "count", "test model", path), 7);
  EXPECT_EQ(ReadDouble(&archive, "seconds", "test model", path), 1.5);
  ReadArchive(&archive, "nested", "test model", path, &nested);
  EXPECT_EQ(ReadInt(&nested, "inner", "test model", "nested"), 3);
}

TEST_F(ModelArchiveTest, BadFilesAndEntriesNameTheFileAndTheEntry) {
  const std::string garbage = (dir_ / "garbage.pt").string();
  WriteFileAtomically(garbage, std::string("not an archive"));
  torch::serialize::InputArchive bad;
  EXPECT_THAT([&] { LoadArchive(garbage, &bad); },
              ThrowsMessage<InputError>(HasSubstr(garbage + ": not a LibTorch archive")));

  const std::string path = WriteTestFile("good.pt");
  torch::serialize::InputArchive archive, nested;
  LoadArchive(path, &archive);
  EXPECT_THAT([&] { CheckHeader(&archive, "smnet.matcher", 2, "matcher model", path); },
              ThrowsMessage<InputError>(HasSubstr(path + ": not a matcher model")));
  EXPECT_THAT([&] { CheckHeader(&archive, "smnet.test", 3, "test model", path); },
              ThrowsMessage<InputError>(HasSubstr(path + ": test model version 2, this build reads 3")));
  EXPECT_THAT([&] { ReadString(&archive, "missing", "test model", path); },
              ThrowsMessage<InputError>(HasSubstr(path + ": not a test model (no string entry 'missing')")));
  EXPECT_THAT([&] { ReadInt(&archive, "text", "test model", path); },
              ThrowsMessage<InputError>(HasSubstr("(no integer entry 'text')")));
  EXPECT_THAT([&] { ReadDouble(&archive, "count", "test model", path); },
              ThrowsMessage<InputError>(HasSubstr("(no number entry 'count')")));
  EXPECT_THAT([&] { ReadArchive(&archive, "text", "test model", path, &nested); },
              ThrowsMessage<InputError>(HasSubstr("(no archive entry 'text')")));
}

}  // namespace
}  // namespace smnet::torch_io
