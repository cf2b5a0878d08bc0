#include "freefloat/transport/fleet_keys.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/transport/curve.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::transport {
namespace {

namespace fs = std::filesystem;

struct FleetDir {
  fs::path path = fs::temp_directory_path() / ("ff-fleet-keys-" + std::to_string(::getpid()));
  FleetDir() { fs::remove_all(path); }
  ~FleetDir() { fs::remove_all(path); }
  std::string public_of(const std::string& role) const {
    return read_public_key((path / (role + ".public")).string());
  }
  std::string error_of(int actors) const {
    try {
      write_fleet_keys(path.string(), actors);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "no error";
  }
};

TEST(FleetKeys, EveryRoleGetsAnOwnerOnlyPairAndTheAllowListsHoldTheirPublicKeys) {
  FleetDir dir;
  const FleetKeys first = write_fleet_keys(dir.path.string(), 3);
  const std::vector<std::string> roles{"learner", "evaluator", "bridge", "operator",
                                       "actor-1", "actor-2",   "actor-3"};
  EXPECT_EQ(fleet_roles(3), roles);
  EXPECT_EQ(first.made, roles);
  EXPECT_TRUE(first.kept.empty());
  for (const std::string& role : roles) {
    const KeyPair keys = read_keypair((dir.path / (role + ".secret")).string());
    EXPECT_EQ(dir.public_of(role), keys.public_key) << role;
    struct stat st {};
    ASSERT_EQ(::stat((dir.path / (role + ".secret")).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u) << role;
  }
  // The learner admits every client of the fleet but the operator; the bridge only the operator.
  const std::vector<std::string> learner_list = read_authorized_keys(first.authorized);
  EXPECT_EQ(first.learner_clients, 6);
  EXPECT_EQ(learner_list,
            (std::vector<std::string>{dir.public_of("learner"), dir.public_of("evaluator"),
                                      dir.public_of("bridge"), dir.public_of("actor-1"),
                                      dir.public_of("actor-2"), dir.public_of("actor-3")}));
  EXPECT_EQ(read_authorized_keys(first.bridge_clients),
            std::vector<std::string>{dir.public_of("operator")});
}

TEST(FleetKeys, ARerunKeepsEveryPairAndAddsOnlyTheNewActors) {
  FleetDir dir;
  write_fleet_keys(dir.path.string(), 2);
  const std::string learner = dir.public_of("learner");
  const std::string actor1 = dir.public_of("actor-1");
  const FleetKeys again = write_fleet_keys(dir.path.string(), 4);
  EXPECT_EQ(again.made, (std::vector<std::string>{"actor-3", "actor-4"}));
  EXPECT_EQ(again.kept.size(), 6u);
  EXPECT_EQ(dir.public_of("learner"), learner);
  EXPECT_EQ(dir.public_of("actor-1"), actor1);
  EXPECT_EQ(read_authorized_keys(again.authorized).size(), 7u);
  const FleetKeys remade = write_fleet_keys(dir.path.string(), 4, /*regenerate=*/true);
  EXPECT_EQ(remade.made.size(), 8u);
  EXPECT_NE(dir.public_of("learner"), learner);
}

TEST(FleetKeys, AHalfPairOrAForeignPublicKeyIsRefusedNamingTheFile) {
  FleetDir dir;
  write_fleet_keys(dir.path.string(), 2);
  fs::remove(dir.path / "actor-2.public");
  std::string error = dir.error_of(2);
  EXPECT_NE(error.find("actor-2.public is missing"), std::string::npos) << error;
  fs::remove(dir.path / "actor-2.secret");
  EXPECT_EQ(dir.error_of(2), "no error");  // neither file: made anew
  common::write_file_atomically((dir.path / "evaluator.public").string(),
                                dir.public_of("learner") + "\n");
  error = dir.error_of(2);
  EXPECT_NE(error.find("evaluator.public does not hold the public key"), std::string::npos)
      << error;
  EXPECT_THROW(write_fleet_keys(dir.path.string(), 0), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::transport
