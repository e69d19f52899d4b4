// Master YAML config: the shipped file loads; bad input names the field.
#include <gtest/gtest.h>
#include <sched.h>

#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <thread>

#include "cdhd/device/sim_device.hpp"
#include "cdhd/master/config.hpp"

namespace cdhd::master {
namespace {

/// The field a config error names when loading `yaml` and building its device, or "<accepted>".
std::string field_of(const std::string& yaml) {
  try {
    const MasterConfig c = parse_master_config(yaml);
    (void)make_device(c, load_master_geometry(c));
  } catch (const common::ConfigError& e) {
    return e.field();
  }
  return "<accepted>";
}

struct Err {
  std::string field, reason;
};

/// The error of parsing `yaml` (without building the device), or {"<accepted>"}.
Err error_of(const std::string& yaml) {
  try {
    (void)parse_master_config(yaml, "m.yaml");
  } catch (const common::ConfigError& e) {
    return {e.field(), e.reason()};
  }
  return {"<accepted>", ""};
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(MasterConfigTest, ShippedConfigLoadsAndBuildsTheSimulatedDevice) {
  const MasterConfig c = load_master_config(shipped_master_config());
  EXPECT_EQ(c.loop.rate_hz, 1000.0);
  ASSERT_EQ(c.loop.sources.size(), 3u);
  EXPECT_EQ(c.loop.sources[0].name, "echo");
  EXPECT_EQ(c.loop.sources[0].id, 1u);
  EXPECT_EQ(c.loop.sources[1].name, "mapper");  // the nodes' default source ids
  EXPECT_EQ(c.loop.sources[1].id, 2u);
  EXPECT_EQ(c.loop.sources[2].name, "environment");
  EXPECT_EQ(c.loop.sources[2].id, 3u);
  EXPECT_EQ(c.device_backend, "sim");
  // The DDS side SCHED_FIFO below the loop (realtime.dds_priority, docs/master.md).
  EXPECT_GT(c.realtime.dds_priority, 0);
  EXPECT_LT(c.realtime.dds_priority, c.realtime.priority);
  ASSERT_EQ(c.backend_sections.count("sim"), 1u);
  const device::SimDeviceConfig sim = device::parse_sim_config(c.backend_sections.at("sim"));
  EXPECT_EQ(sim.motion, device::SimMotion::kLissajous);
  EXPECT_NEAR(sim.amplitude[3], 3.0 * std::numbers::pi / 180.0, 1e-12);  // degrees in YAML
  const device::Geometry g = load_master_geometry(c);
  const auto dev = make_device(c, g);
  EXPECT_STREQ(dev->backend_name(), "sim");
}

TEST(MasterConfigTest, ErrorsNameTheField) {
  EXPECT_EQ(field_of("loop: {rat_hz: 1000}"), "loop.rat_hz");
  EXPECT_EQ(field_of("loop: {rate_hz: fast}"), "loop.rate_hz");
  EXPECT_EQ(field_of("loop: {rate_hz: 20}"), "loop.rate_hz");
  EXPECT_EQ(field_of("device: {sim: {motion: spiral}}"), "device.sim.motion");
  EXPECT_EQ(field_of("device: {sim: {amplitude: [1, 2]}}"), "device.sim.amplitude");
  EXPECT_EQ(field_of("sources: [{id: 3}]"), "sources[0].name");
  EXPECT_EQ(field_of("sources: [{name: a, id: 3, fade_in_s: -1}]"), "sources[0].fade_in_s");
  EXPECT_EQ(field_of("sources: [{name: a, id: 3}, {name: b, id: 3}]"), "sources[1].id");
  EXPECT_EQ(field_of("realtime: {priority: 120}"), "realtime.priority");
  EXPECT_EQ(field_of("realtime: {spin_us: 900}"), "realtime.spin_us");
  EXPECT_EQ(field_of("realtime: {spin_us: 50}"), "<accepted>");
  EXPECT_EQ(field_of("colour: blue"), "colour");
  EXPECT_EQ(field_of("device: {backend: sim, simm: {}}"), "device.simm");
  EXPECT_EQ(field_of("loop: {rate_hz: 4000}"), "<accepted>");
  MasterConfig c;
  c.device_backend = "nosuch";
  EXPECT_THROW((void)make_device(c, device::load_geometry(device::shipped_config("default.yaml"))),
               common::ConfigError);
}

TEST(MasterConfigTest, ReadsEveryKey) {
  const MasterConfig c = parse_master_config(R"(
loop:
  rate_hz: 2000
  status_rate_hz: 50
  fault_hold_s: 1.5
  max_cable_speed_mm_s: 3000
  max_dpk_residual_mm: 0.25
  velocity_cutoff_hz: 40
  pause_on_presence_lost: false
  dpk_max_iterations: 12
  wrench: paper
realtime: {priority: 0, lock_memory: false, cpu: -1, spin_us: 0, isolate_cpu: false}
device:
  backend: sim
  geometry: table1.yaml
  sim: {noise_mm: 0.001}
dds: {profiles_file: p.xml, participant_profile: pp, device_name: rig/a, stream_qos: light}
enable_on_start: true
sources:
  - {name: a, id: 7, gain: 0.5, max_force_n: 5, max_moment_nm: 0.2, max_grasp_nm: 0.1,
     reject_force_n: 50, reject_moment_nm: 2, reject_grasp_nm: 0.5, fade_out_s: 0.02,
     fade_in_s: 0.3, hold_s: 0.01}
  - {name: b, id: 8}
)");
  EXPECT_EQ(c.loop.rate_hz, 2000.0);
  EXPECT_EQ(c.loop.status_rate_hz, 50.0);
  EXPECT_EQ(c.loop.fault_hold_s, 1.5);
  EXPECT_EQ(c.loop.estimator.max_cable_speed_mm_s, 3000.0);
  EXPECT_EQ(c.loop.estimator.max_dpk_residual_mm, 0.25);
  EXPECT_EQ(c.loop.estimator.velocity_cutoff_hz, 40.0);
  EXPECT_FALSE(c.loop.pause_on_presence_lost);
  EXPECT_EQ(c.loop.estimator.dpk.max_iterations, 12);
  EXPECT_EQ(c.loop.estimator.wrench, device::WrenchDefinition::kPaper);
  EXPECT_EQ(c.realtime.priority, 0);
  EXPECT_FALSE(c.realtime.lock_memory);
  EXPECT_EQ(c.realtime.cpu, -1);
  EXPECT_EQ(c.realtime.spin_us, 0);
  EXPECT_FALSE(c.realtime.isolate_cpu);
  EXPECT_EQ(c.geometry, "table1.yaml");
  ASSERT_EQ(c.backend_sections.count("sim"), 1u);
  EXPECT_EQ(c.backend_sections.at("sim")["noise_mm"].as<double>(), 0.001);
  EXPECT_EQ(c.dds.profiles_file, "p.xml");
  EXPECT_EQ(c.dds.participant_profile, "pp");
  EXPECT_EQ(c.dds.device_name, "rig/a");
  EXPECT_EQ(c.dds.stream_qos, "light");
  EXPECT_TRUE(c.enable_on_start);
  ASSERT_EQ(c.loop.sources.size(), 2u);
  const SourceConfig& a = c.loop.sources[0];
  EXPECT_EQ(a.id, 7u);
  EXPECT_EQ(a.gain, 0.5);
  EXPECT_EQ(a.max_force_n, 5.0);
  EXPECT_EQ(a.reject_grasp_nm, 0.5);
  EXPECT_EQ(a.fade_out_s, 0.02);
  EXPECT_EQ(a.hold_s, 0.01);
  // Optional source keys: SourceConfig's defaults, but the reject bounds inside their ranges.
  const SourceConfig& b = c.loop.sources[1];
  EXPECT_EQ(b.max_force_n, SourceConfig{}.max_force_n);
  EXPECT_EQ(b.fade_in_s, SourceConfig{}.fade_in_s);
  EXPECT_EQ(b.reject_force_n, 100.0);
  EXPECT_EQ(b.reject_moment_nm, 5.0);
  EXPECT_EQ(b.reject_grasp_nm, 1.0);
}

TEST(MasterConfigTest, EveryNumberIsCheckedAgainstItsRangeAndUnit) {
  Err e = error_of("loop: {rate_hz: 4001}");
  EXPECT_EQ(e.field, "loop.rate_hz");
  EXPECT_EQ(e.reason, "must be in [100, 4000] Hz, not 4001");
  e = error_of("loop: {fault_hold_s: 61}");
  EXPECT_EQ(e.field, "loop.fault_hold_s");
  e = error_of("loop: {max_cable_speed_mm_s: 10001}");
  EXPECT_EQ(e.field, "loop.max_cable_speed_mm_s");
  e = error_of("loop: {max_dpk_residual_mm: 0}");
  EXPECT_EQ(e.field, "loop.max_dpk_residual_mm");
  e = error_of("loop: {max_dpk_residual_mm: 5.5}");
  EXPECT_EQ(e.field, "loop.max_dpk_residual_mm");
  e = error_of("loop: {dpk_max_iterations: 51}");
  EXPECT_EQ(e.field, "loop.dpk_max_iterations");
  e = error_of("loop: {dpk_max_iterations: 0}");
  EXPECT_EQ(e.field, "loop.dpk_max_iterations");
  e = error_of("loop: {wrench: whole_hand}");
  EXPECT_EQ(e.field, "loop.wrench");
  EXPECT_TRUE(has(e.reason, "did you mean 'whole-hand'")) << e.reason;
  e = error_of("loop: {rate_hz: .inf}");
  EXPECT_TRUE(has(e.reason, "finite")) << e.reason;
  e = error_of("realtime: {cpu: -2}");
  EXPECT_EQ(e.field, "realtime.cpu");
  // A CPU the machine does not have is refused at config time, naming the CPUs there are
  // (it was accepted, with a warning when the loop thread could not pin).
  const int missing_cpu = static_cast<int>(std::thread::hardware_concurrency());
  e = error_of("realtime: {cpu: " + std::to_string(missing_cpu) + "}");
  EXPECT_EQ(e.field, "realtime.cpu");
  EXPECT_TRUE(has(e.reason, "CPU " + std::to_string(missing_cpu) + " is not available"))
      << e.reason;
  EXPECT_TRUE(has(e.reason, "CPUs available: 0")) << e.reason;
  EXPECT_EQ(error_of("realtime: {cpu: " + std::to_string(sched_getcpu()) + "}").field,
            "<accepted>");
  e = error_of("realtime: {spin_us: 501}");
  EXPECT_EQ(e.reason, "must be in [0, 500] µs, not 501");
  // realtime.dds_priority: in [0, 98] and below the loop's priority when that is > 0.
  e = error_of("realtime: {priority: 50, dds_priority: 50}");
  EXPECT_EQ(e.field, "realtime.dds_priority");
  EXPECT_TRUE(has(e.reason, "must be below realtime.priority (50), not 50")) << e.reason;
  e = error_of("realtime: {priority: 50, dds_priority: 70}");
  EXPECT_EQ(e.field, "realtime.dds_priority");
  e = error_of("realtime: {dds_priority: 99}");
  EXPECT_EQ(e.field, "realtime.dds_priority");
  e = error_of("realtime: {dds_priority: -1}");
  EXPECT_EQ(e.field, "realtime.dds_priority");
  EXPECT_EQ(error_of("realtime: {priority: 50, dds_priority: 49}").field, "<accepted>");
  EXPECT_EQ(error_of("realtime: {priority: 0, dds_priority: 40}").field, "<accepted>");
  EXPECT_EQ(parse_master_config("realtime: {priority: 0, dds_priority: 40}").realtime.dds_priority,
            40);
  e = error_of("dds: {device_name: ''}");
  EXPECT_EQ(e.field, "dds.device_name");
  e = error_of("dds: {stream_qos: heavy}");
  EXPECT_EQ(e.field, "dds.stream_qos");
  e = error_of("device: {backend: ''}");
  EXPECT_EQ(e.field, "device.backend");
  e = error_of("device: {sim: 3}");
  EXPECT_EQ(e.field, "device.sim");
  e = error_of("device: {backnd: sim}");
  EXPECT_EQ(e.field, "device.backnd");
  EXPECT_TRUE(has(e.reason, "did you mean 'backend'")) << e.reason;
  const std::string src = "sources: [{name: a, id: 1, ";
  EXPECT_EQ(error_of(src + "gain: 11}]").field, "sources[0].gain");
  EXPECT_EQ(error_of(src + "max_force_n: 101}]").field, "sources[0].max_force_n");
  EXPECT_EQ(error_of(src + "max_force_n: 0}]").field, "sources[0].max_force_n");
  EXPECT_EQ(error_of(src + "max_moment_nm: 6}]").field, "sources[0].max_moment_nm");
  EXPECT_EQ(error_of(src + "max_grasp_nm: 1.5}]").field, "sources[0].max_grasp_nm");
  EXPECT_EQ(error_of(src + "reject_force_n: 200}]").field, "sources[0].reject_force_n");
  EXPECT_EQ(error_of(src + "reject_moment_nm: 10}]").field, "sources[0].reject_moment_nm");
  EXPECT_EQ(error_of(src + "reject_grasp_nm: 5}]").field, "sources[0].reject_grasp_nm");
  e = error_of(src + "fade_out_s: 0.005}]");
  EXPECT_EQ(e.field, "sources[0].fade_out_s");
  EXPECT_EQ(e.reason, "must be in [0.01, 10] s, not 0.005");
  EXPECT_EQ(error_of(src + "fade_in_s: 0}]").field, "sources[0].fade_in_s");
  EXPECT_EQ(error_of(src + "hold_s: 0.0001}]").field, "sources[0].hold_s");
  EXPECT_EQ(error_of(src + "hold_s: 2}]").field, "sources[0].hold_s");
  EXPECT_EQ(error_of("sources: [{name: a, id: 0}]").field, "sources[0].id");
  EXPECT_EQ(error_of("sources: [{name: '', id: 1}]").field, "sources[0].name");
  std::string nine = "sources:\n";
  for (int i = 1; i <= 9; ++i)
    nine += "  - {name: s" + std::to_string(i) + ", id: " + std::to_string(i) + "}\n";
  EXPECT_EQ(error_of(nine).field, "sources");
  EXPECT_EQ(error_of("loop: {rate_hz: 100}\nsources: [{name: a, id: 1, hold_s: 0.02}]").field,
            "<accepted>");
  // A hold of 15 ms is below two periods at 100 Hz: the relation refuses it.
  EXPECT_EQ(error_of("loop: {rate_hz: 100}\nsources: [{name: a, id: 1, hold_s: 0.015}]").field,
            "sources[0].hold_s");
}

TEST(MasterConfigTest, RelationsToTheLoopPeriodAreChecked) {
  // Fades of at least 4 periods, a stale age of at least 2, status and cutoff below the rate.
  Err e = error_of("loop: {rate_hz: 200}\nsources: [{name: a, id: 1, fade_out_s: 0.01}]");
  EXPECT_EQ(e.field, "sources[0].fade_out_s");
  EXPECT_TRUE(has(e.reason, "at least 0.02 s")) << e.reason;
  e = error_of("loop: {rate_hz: 200}\nsources: [{name: a, id: 1, fade_in_s: 0.019}]");
  EXPECT_EQ(e.field, "sources[0].fade_in_s");
  e = error_of("sources: [{name: a, id: 1, hold_s: 0.0015}]");
  EXPECT_EQ(e.field, "sources[0].hold_s");
  EXPECT_TRUE(has(e.reason, "at least 0.002 s")) << e.reason;
  EXPECT_EQ(error_of("sources: [{name: a, id: 1, hold_s: 0.002}]").field, "<accepted>");
  EXPECT_EQ(error_of("loop: {rate_hz: 4000}\nsources: [{name: a, id: 1, hold_s: 0.0005}]").field,
            "<accepted>");
  EXPECT_EQ(error_of("loop: {rate_hz: 200, status_rate_hz: 300}").field, "loop.status_rate_hz");
  EXPECT_EQ(error_of("loop: {rate_hz: 200, velocity_cutoff_hz: 101}").field,
            "loop.velocity_cutoff_hz");
  // The same checks on a config changed after loading (command-line overrides).
  MasterConfig c = parse_master_config("sources: [{name: a, id: 1, hold_s: 0.005}]");
  c.loop.rate_hz = 300;  // 2 periods: 6.7 ms
  EXPECT_THROW(validate(c), common::ConfigError);
}

TEST(MasterConfigTest, EmptyCommentOnlyAndDuplicateKeysAreErrors) {
  for (const char* text : {"", "  \n", "# only a comment\n", "# one\n\n# two\n"}) {
    const Err e = error_of(text);
    EXPECT_EQ(e.field, "m.yaml") << "'" << text << "'";
    EXPECT_TRUE(has(e.reason, "empty configuration")) << e.reason;
  }
  Err e = error_of("loop:\n  rate_hz: 1000\n  rate_hz: 2000\n");
  EXPECT_EQ(e.field, "loop.rate_hz");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of("loop: {rate_hz: 1000}\nloop: {rate_hz: 2000}\n");
  EXPECT_EQ(e.field, "loop");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of("device:\n  sim: {}\n  sim: {}\n");
  EXPECT_EQ(e.field, "device.sim");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of("sources: [{name: a, id: 1, id: 2}]");
  EXPECT_EQ(e.field, "sources[0].id");
  EXPECT_TRUE(has(e.reason, "duplicate key")) << e.reason;
  e = error_of("loop: [1, 2]");
  EXPECT_EQ(e.field, "loop");
  e = error_of("- a\n- b\n");
  EXPECT_EQ(e.field, "m.yaml");
}

TEST(MasterConfigTest, KeysTableListsEveryKey) {
  const std::string t = master_config_keys();
  for (const char* key : {"loop.rate_hz",
                          "loop.status_rate_hz",
                          "loop.fault_hold_s",
                          "loop.max_cable_speed_mm_s",
                          "loop.max_dpk_residual_mm",
                          "loop.velocity_cutoff_hz",
                          "loop.pause_on_presence_lost",
                          "loop.dpk_max_iterations",
                          "loop.wrench",
                          "realtime.priority",
                          "realtime.lock_memory",
                          "realtime.cpu",
                          "realtime.spin_us",
                          "realtime.isolate_cpu",
                          "device.backend",
                          "device.geometry",
                          "device.<backend>",
                          "dds.profiles_file",
                          "dds.participant_profile",
                          "dds.device_name",
                          "dds.stream_qos",
                          "sources",
                          "sources[].name",
                          "sources[].id",
                          "sources[].gain",
                          "sources[].max_force_n",
                          "sources[].max_moment_nm",
                          "sources[].max_grasp_nm",
                          "sources[].reject_force_n",
                          "sources[].reject_moment_nm",
                          "sources[].reject_grasp_nm",
                          "sources[].fade_out_s",
                          "sources[].fade_in_s",
                          "sources[].hold_s",
                          "enable_on_start"}) {
    EXPECT_TRUE(has(t, "| " + std::string(key) + " ")) << key << "\n" << t;
  }
}

TEST(MasterConfigTest, HelpListsTheMasterAndSimKeys) {
  const std::string cmd = std::string(CDHD_BINARY_DIR) + "/master/cdhd-master --help";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  EXPECT_EQ(pclose(p), 0) << out;
  EXPECT_TRUE(has(out, master_config_keys())) << out;
  EXPECT_TRUE(has(out, device::sim_config_keys())) << out;
}

TEST(MasterConfigTest, DeviceIdIsConfiguredOrDerivedFromTheNameAndNeverZero) {
  // FNV-1a 32-bit reference values (the offset basis for "", and "a").
  EXPECT_EQ(device_id_for(""), 0x811c9dc5u);
  EXPECT_EQ(device_id_for("a"), 0xe40c292cu);
  EXPECT_NE(device_id_for("cdhd"), device_id_for("cdhd2"));
  const MasterConfig d = parse_master_config("dds: {device_name: rig/a}");
  EXPECT_EQ(d.dds.device_id, 0u);  // not configured
  EXPECT_EQ(effective_device_id(d.dds), device_id_for("rig/a"));
  const MasterConfig c = parse_master_config("dds: {device_name: rig/a, device_id: 4294967295}");
  EXPECT_EQ(effective_device_id(c.dds), 4294967295u);
  EXPECT_EQ(error_of("dds: {device_id: 0}").field, "dds.device_id");
  EXPECT_EQ(error_of("dds: {device_id: 4294967296}").field, "dds.device_id");
  EXPECT_EQ(error_of("dds: {device_id: -1}").field, "dds.device_id");
}

TEST(MasterConfigTest, DocsListTheKeysAsTheParserStatesThem) {
  std::ifstream in(std::string(CDHD_SOURCE_DIR) + "/docs/config.md");
  const std::string doc{std::istreambuf_iterator<char>(in), {}};
  const std::string begin = "<!-- master keys: begin -->\n", end = "<!-- master keys: end -->";
  const auto b = doc.find(begin), e = doc.find(end);
  if (b == std::string::npos || e == std::string::npos) {
    GTEST_SKIP() << "docs/config.md has no master keys table yet: paste master_config_keys() "
                    "between '<!-- master keys: begin -->' and '<!-- master keys: end -->'";
  }
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), master_config_keys())
      << "paste master_config_keys() into docs/config.md";
}

}  // namespace
}  // namespace cdhd::master
