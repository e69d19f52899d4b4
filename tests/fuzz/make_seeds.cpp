// Writes serialised seeds of the sample fuzz targets into tests/fuzz/corpus/<target>/:
// real samples (as Fast DDS sends them) of PoseGrasp, ForceCommand, OperatingStateCommand.
//   fuzz-make-seeds CORPUS_DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "cdhd/common/dds_types.hpp"
#include "fuzz_support.hpp"

namespace {
namespace msg = cdhd::common::msg;
using cdhd::common::WireTraits;

template <typename Wire>
void write(const std::filesystem::path& dir, const std::string& name,
           const typename WireTraits<Wire>::Plain& plain) {
  Wire wire;
  WireTraits<Wire>::to_wire(plain, wire);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary)
      << cdhd::fuzz::serialize<typename WireTraits<Wire>::PubSub>(wire);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz-make-seeds CORPUS_DIR\n");
    return 2;
  }
  const std::filesystem::path root = argv[1];
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {
    msg::ForceCommand c;
    c.source_id = 7;
    c.header.seq = 5;
    c.pose_seq = 3;
    c.force = {1.0, -2.0, 0.5};
    c.torque = {0.01, 0.0, 0.02};
    c.grasp_moment = 0.05;
    write<::cdhd::ForceCommand>(root / "fuzz_force_command", "valid", c);
    c.force = {nan, 0.0, 0.0};
    write<::cdhd::ForceCommand>(root / "fuzz_force_command", "nan_force", c);
    c.force = {500.0, 0.0, 0.0};
    write<::cdhd::ForceCommand>(root / "fuzz_force_command", "over_range", c);
    c.force = {1.0, 0.0, 0.0};
    c.header.stamp_ns = 1;
    write<::cdhd::ForceCommand>(root / "fuzz_force_command", "old_stamp", c);
  }
  {
    msg::PoseGrasp p;
    p.header.seq = 9;
    p.header.stamp_ns = 1700000000000000000ull;
    p.device_id = msg::device_id_for("cdhd");
    p.position = {0.01, -0.04, -0.01};
    p.linear_velocity = {0.1, 0.0, 0.0};
    p.grasp = 0.4;
    write<::cdhd::PoseGrasp>(root / "fuzz_pose_grasp", "valid", p);
    p.position = {nan, 0.0, 0.0};
    write<::cdhd::PoseGrasp>(root / "fuzz_pose_grasp", "nan_position", p);
    p.position = {1e300, -1e300, 0.0};
    write<::cdhd::PoseGrasp>(root / "fuzz_pose_grasp", "huge_position", p);
  }
  {
    msg::OperatingStateCommand c;
    c.device_id = 0x1234;
    const char* names[] = {"enable", "disable", "pause", "resume", "home", "clear_fault"};
    for (int k = 0; k < 6; ++k) {
      c.command = static_cast<msg::OperatingCommandKind>(k);
      write<::cdhd::OperatingStateCommand>(root / "fuzz_state_command", names[k], c);
    }
    c.command = static_cast<msg::OperatingCommandKind>(99);
    write<::cdhd::OperatingStateCommand>(root / "fuzz_state_command", "unknown_code", c);
  }
  std::printf("seeds written under %s\n", root.c_str());
  return 0;
}
