// `freefloat keygen` and `freefloat bench ingest`, run as a user would.
#include "freefloat/transport/curve.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>

namespace freefloat::transport {
namespace {

struct CommandResult {
  int status;
  std::string out;
};

CommandResult run(const std::string& args) {
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  for (std::size_t n; (n = std::fread(buf.data(), 1, buf.size(), p)) > 0;)
    out.append(buf.data(), n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

TEST(Cli, KeygenWritesAUsableOwnerOnlyKeyPair) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("ff-keygen-" + std::to_string(::getpid())))
          .string();
  std::filesystem::remove_all(dir);
  CommandResult r = run("keygen --out " + dir + " --name actor1");
  ASSERT_EQ(r.status, 0) << r.out;
  const KeyPair k = read_keypair(dir + "/actor1.secret");
  EXPECT_EQ(read_public_key(dir + "/actor1.public"), k.public_key);
  EXPECT_NE(r.out.find(k.public_key), std::string::npos) << r.out;
  struct stat st {};
  ASSERT_EQ(::stat((dir + "/actor1.secret").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  r = run("keygen --out " + dir + " --name actor1");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--force"), std::string::npos) << r.out;
  EXPECT_EQ(run("keygen --out " + dir + " --name actor1 --force").status, 0);
  EXPECT_NE(read_keypair(dir + "/actor1.secret").secret_key, k.secret_key);
  std::filesystem::remove_all(dir);
}

TEST(Cli, KeygenFleetWritesEveryRoleAndSaysWhatItMadeAndKept) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("ff-keygen-fleet-" + std::to_string(::getpid())))
          .string();
  std::filesystem::remove_all(dir);
  CommandResult r = run("keygen --fleet " + dir + " --actors 2");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("made 6 pair(s)"), std::string::npos) << r.out;
  EXPECT_EQ(read_authorized_keys(dir + "/authorized").size(), 5u);
  r = run("keygen --fleet " + dir + " --actors 2");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("made 0 pair(s) (none), kept 6"), std::string::npos) << r.out;
  r = run("keygen");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--fleet DIR"), std::string::npos) << r.out;
  EXPECT_EQ(run("keygen --out " + dir + " --fleet " + dir).status, 1);
  std::filesystem::remove_all(dir);
}

TEST(Cli, BenchIngestPrintsJsonLines) {
  CommandResult r = run("bench ingest --pushers 2 --seconds 0.3 --warmup 0.1 --batch 32");
  ASSERT_EQ(r.status, 0) << r.out;
  std::istringstream lines(r.out);
  std::string line;
  bool saw_decode = false, saw_ingest = false;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);  // every line is one JSON object
    if (j["bench"] == "ingest_decode") saw_decode = true;
    if (j["bench"] == "ingest") {
      saw_ingest = true;
      EXPECT_EQ(j["pushers"], 2);
      EXPECT_EQ(j["batch"], 32);
      EXPECT_EQ(j["rejected"], 0);
      EXPECT_GT(j["transitions"].get<double>(), 0);
      EXPECT_GT(j["transitions_per_s"].get<double>(), 0);
    }
  }
  EXPECT_TRUE(saw_decode && saw_ingest) << r.out;
  const CommandResult bad = run("bench ingest --pushers 0");
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.out.find("--pushers"), std::string::npos) << bad.out;
}

}  // namespace
}  // namespace freefloat::transport
