// YAML configuration of the master process, read through the table-driven binding
// (common::YamlSchema): one type, range and unit for every key.
#include "cdhd/master/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "cdhd/common/config_file.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/yaml_binding.hpp"

namespace cdhd::master {

using device::ConfigError;

namespace {

using Number = common::YamlSchema::Number;
using Integer = common::YamlSchema::Integer;

// Relations between keys the single-key ranges cannot state (validate(MasterConfig)):
constexpr double kMinFadePeriods = 4.0;  // a fade lasts at least this many loop periods
constexpr double kMinHoldPeriods = 2.0;  // a source is stale after at least two periods

// Defaults of the reject bounds inside their ranges (SourceConfig's own are wider).
constexpr double kDefaultRejectForceN = 100.0;
constexpr double kDefaultRejectMomentNm = 5.0;
constexpr double kDefaultRejectGraspNm = 1.0;

Number num(double lo, double hi, const char* unit, const char* doc) {
  return {.min = lo, .max = hi, .unit = unit, .optional = true, .doc = doc};
}

void bind_loop(common::YamlSchema& l, LoopConfig& c) {
  l.number("rate_hz", &c.rate_hz, num(100, 4000, "Hz", "haptic loop rate (--rate)"));
  l.number("status_rate_hz", &c.status_rate_hz,
           num(1, 4000, "Hz", "<dev>/status rate, at most rate_hz"));
  l.number("fault_hold_s", &c.fault_hold_s,
           num(0, 60, "s", "FAULT: hold t_min pretension this long, then motor power off"));
  l.number("max_cable_speed_mm_s", &c.estimator.max_cable_speed_mm_s,
           num(1, 10000, "mm/s", "a faster length change between two cycles is an encoder jump"));
  l.number("max_dpk_residual_mm", &c.estimator.max_dpk_residual_mm,
           num(0.001, 5, "mm", "a larger DPK least-squares residual is a DPK failure"));
  l.number("velocity_cutoff_hz", &c.estimator.velocity_cutoff_hz,
           num(1, 1000, "Hz", "low-pass of the finite-difference twist, at most rate_hz / 2"));
  l.boolean("pause_on_presence_lost", &c.pause_on_presence_lost,
            {.optional = true, .doc = "ENABLED -> PAUSED when the presence button drops"});
  l.integer("dpk_max_iterations", &c.estimator.dpk.max_iterations,
            {.min = 1, .max = 50, .optional = true, .doc = "DPK Newton iterations per cycle"});
  l.integer("stall_periods", &c.stall_periods,
            {.min = 2,
             .max = 100000,
             .optional = true,
             .doc = "a gap of more periods between two cycles (a frozen or starved process) is a "
                    "stall: sources fade in again"});
  l.integer("cold_iterations_per_cycle", &c.estimator.cold_iterations_per_cycle,
            {.min = 1,
             .max = 20,
             .optional = true,
             .doc = "cold start: DPK iterations per cycle (bounds the cycle time)"});
  l.integer("cold_max_cycles", &c.estimator.cold_max_cycles,
            {.min = 1,
             .max = 10000,
             .optional = true,
             .doc = "cold start: cycles before it has failed (FAULT)"});
  l.choice("wrench", &c.estimator.wrench,
           {{"whole-hand", device::WrenchDefinition::kWholeHand},
            {"paper", device::WrenchDefinition::kPaper}},
           {.optional = true, .doc = "wrench definition (docs/model.md)"});
}

void bind_source(common::YamlSchema& item, SourceConfig& s) {
  s.reject_force_n = kDefaultRejectForceN;
  s.reject_moment_nm = kDefaultRejectMomentNm;
  s.reject_grasp_nm = kDefaultRejectGraspNm;
  item.text("name", &s.name, {.pattern = "[A-Za-z0-9_.+ -]{1,64}", .doc = "unique"});
  item.integer("id", &s.id,
               {.min = 1, .max = 4294967295LL, .doc = "unique source key on <dev>/servo_cf"});
  item.number("gain", &s.gain, num(0, 10, "", "multiplies the source's wrench"));
  item.number("max_force_n", &s.max_force_n, num(0.1, 100, "N", "|F| saturation after the gain"));
  item.number("max_moment_nm", &s.max_moment_nm,
              num(0.01, 5, "N·m", "|M| saturation after the gain"));
  item.number("max_grasp_nm", &s.max_grasp_nm,
              num(0.01, 1, "N·m", "|τρ| saturation after the gain"));
  item.number("reject_force_n", &s.reject_force_n,
              num(0.1, 100, "N", "a sample with a larger |F| is rejected"));
  item.number("reject_moment_nm", &s.reject_moment_nm,
              num(0.01, 5, "N·m", "a sample with a larger |M| is rejected"));
  item.number("reject_grasp_nm", &s.reject_grasp_nm,
              num(0.01, 1, "N·m", "a sample with a larger |τρ| is rejected"));
  item.number("fade_out_s", &s.fade_out_s,
              num(0.01, 10, "s", "full contribution to zero on loss, at least 4 loop periods"));
  item.number("fade_in_s", &s.fade_in_s,
              num(0.01, 10, "s", "zero to full contribution on return, at least 4 loop periods"));
  item.number("hold_s", &s.hold_s,
              num(0.0005, 1, "s",
                  "the last command is held through gaps this long, then fades out; at least 2 "
                  "loop periods"));
  item.number("max_pose_age_s", &s.max_pose_age_s,
              num(0.001, 1, "s", "a command answering an older pose is rejected (stale answer)"));
  item.number("max_stamp_skew_s", &s.max_stamp_skew_s,
              num(0.001, 3600, "s",
                  "a command stamped further than this from the master's clock is rejected"));
  item.text("identity", &s.identity,
            {.non_empty = false,
             .pattern = "[A-Za-z0-9_.-]{0,64}",
             .optional = true,
             .doc = "under DDS Security: the certificate CN of the only node that may write "
                    "this id (empty: any authorised force source)"});
}

void bind_budgets(common::YamlSchema& b, RunBudgets& r) {
  b.integer("max_overruns", &r.max_overruns,
            {.min = -1,
             .max = 1000000000000LL,
             .optional = true,
             .doc = "cycles that overran their period, at most (-1: not checked)"});
  b.number("max_overrun_fraction", &r.max_overrun_fraction,
           num(-1, 1, "", "overrun cycles / cycles, at most (-1: not checked)"));
  b.number("max_jitter_p99_us", &r.max_jitter_p99_us,
           num(-1, 1e6, "µs",
               "period jitter p99 (wake-up vs the ideal period start), at most (-1: not "
               "checked)"));
  b.number("max_deadline_misses_per_s", &r.max_deadline_misses_per_s,
           num(-1, 1e6, "1/s",
               "missed 2 ms deadlines per second of run, per stream (servo_cf of each source, "
               "measured_cp offered; -1: not checked); a stream silent all run misses 500 per "
               "second"));
  b.number("max_lost_fraction", &r.max_lost_fraction,
           num(-1, 1, "",
               "per source: samples lost on the wire / (received + lost), at most (-1: not "
               "checked)"));
  b.number(
      "max_superseded_fraction", &r.max_superseded_fraction,
      num(-1, 1, "", "poses superseded before sending / poses posted, at most (-1: not checked)"));
}

common::YamlSchema master_schema(MasterConfig& c) {
  common::YamlSchema s;
  s.section("loop", [&](common::YamlSchema& l) { bind_loop(l, c.loop); },
            {.optional = true, .doc = "the haptic loop"});
  s.section("realtime",
            [&](common::YamlSchema& r) { common::bind_realtime_options(r, c.realtime); },
            {.optional = true, .doc = "scheduling of the loop thread and the DDS threads"});
  s.section("device",
            [&](common::YamlSchema& d) {
              d.text("backend", &c.device_backend,
                     {.pattern = "[A-Za-z0-9_-]+(:.+)?",
                      .optional = true,
                      .doc = "device URI <backend>[:<address>] (--device)"});
              d.text("geometry", &c.geometry,
                     {.optional = true, .doc = "a path, or a config shipped in deploy/configs"});
              d.passthrough(
                  "<backend>",
                  [&c](const std::string& key, const YAML::Node& value, const std::string&) {
                    c.backend_sections[key] = YAML::Clone(value);
                  },
                  {.pattern = "[A-Za-z0-9_-]+",
                   .doc = "a registered backend's own section, read by that backend"});
            },
            {.optional = true, .doc = "the device backend"});
  s.section("dds",
            [&](common::YamlSchema& d) {
              d.text("profiles_file", &c.dds.profiles_file,
                     {.non_empty = false,
                      .optional = true,
                      .doc = "Fast DDS XML profiles (empty: the shipped ones)"});
              d.text("participant_profile", &c.dds.participant_profile,
                     {.non_empty = false,
                      .optional = true,
                      .doc = "participant profile (empty: the DDS layer's default)"});
              d.text("device_name", &c.dds.device_name,
                     {.pattern = "[A-Za-z0-9_][A-Za-z0-9_/.-]{0,63}",
                      .optional = true,
                      .doc = "topic prefix <dev>/measured_cp ..."});
              d.choice<std::string>("stream_qos", &c.dds.stream_qos,
                                    {{"spec", "spec"}, {"light", "light"}},
                                    {.optional = true, .doc = "1 kHz stream QoS (docs/dds.md)"});
              d.integer("device_id", &c.dds.device_id,
                        {.min = 1,
                         .max = 4294967295LL,
                         .optional = true,
                         .doc = "id on every published sample (--device-id; default 0 = "
                                "FNV-1a of device_name)"});
            },
            {.optional = true, .doc = "DDS"});
  s.list("sources", &c.loop.sources, bind_source,
         {.max_size = static_cast<std::size_t>(kMaxSources),
          .optional = true,
          .doc = "force sources on <dev>/servo_cf"});
  s.section("budgets", [&](common::YamlSchema& b) { bind_budgets(b, c.budgets); },
            {.optional = true,
             .doc = "the run's verdict: a missed budget makes cdhd-master exit with 4"});
  s.boolean("enable_on_start", &c.enable_on_start,
            {.optional = true, .doc = "enable force rendering on start (--enable)"});
  return s;
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void require_at_least(const std::string& field, double v, double lo, const std::string& why) {
  if (!(v >= lo))
    throw ConfigError(field, "must be at least " + fmt(lo) + " s (" + why + "), not " + fmt(v));
}

}  // namespace

std::string master_config_keys() {
  MasterConfig c;
  return master_schema(c).describe();
}

void validate(const MasterConfig& c) {
  const LoopConfig& l = c.loop;
  common::require_positive("loop.rate_hz", l.rate_hz);
  const double period_s = 1.0 / l.rate_hz;
  if (!(l.status_rate_hz <= l.rate_hz)) {
    throw ConfigError("loop.status_rate_hz", "must be at most loop.rate_hz (" + fmt(l.rate_hz) +
                                                 " Hz), not " + fmt(l.status_rate_hz));
  }
  if (!(l.estimator.velocity_cutoff_hz <= 0.5 * l.rate_hz)) {
    throw ConfigError("loop.velocity_cutoff_hz", "must be at most loop.rate_hz / 2 (" +
                                                     fmt(0.5 * l.rate_hz) + " Hz), not " +
                                                     fmt(l.estimator.velocity_cutoff_hz));
  }
  for (std::size_t i = 0; i < l.sources.size(); ++i) {
    const SourceConfig& s = l.sources[i];
    const std::string at = "sources[" + std::to_string(i) + "].";
    const std::string fade = fmt(kMinFadePeriods) + " loop periods: a fade must not step";
    require_at_least(at + "fade_out_s", s.fade_out_s, kMinFadePeriods * period_s, fade);
    require_at_least(at + "fade_in_s", s.fade_in_s, kMinFadePeriods * period_s, fade);
    require_at_least(at + "hold_s", s.hold_s, kMinHoldPeriods * period_s,
                     fmt(kMinHoldPeriods) + " loop periods");
  }
  validate(l);
  common::validate_realtime_options(c.realtime);
}

std::uint32_t effective_device_id(const DdsConfig& config) noexcept {
  return config.device_id != 0 ? config.device_id : common::msg::device_id_for(config.device_name);
}

MasterConfig parse_master_config(const std::string& yaml_text, const std::string& origin) {
  MasterConfig c;
  master_schema(c).read_text(yaml_text, origin);
  validate(c);
  return c;
}

MasterConfig load_master_config(const std::string& path) {
  return parse_master_config(common::read_config_file(path, "master config"), path);
}

std::string shipped_master_config(const std::string& file_name) {
  return common::deploy_file("master/" + file_name);
}

device::Geometry load_master_geometry(const MasterConfig& config) {
  if (std::filesystem::exists(config.geometry)) return device::load_geometry(config.geometry);
  return device::load_geometry(device::shipped_config(config.geometry));
}

std::unique_ptr<device::Device> make_device(const MasterConfig& config, const device::Geometry& g) {
  const std::string backend = device::parse_device_uri(config.device_backend).backend;
  for (const auto& [name, section] : config.backend_sections) {
    const std::vector<std::string> known = device::registered_backends();
    if (name != backend && std::find(known.begin(), known.end(), name) == known.end()) {
      throw ConfigError("device." + name, "unknown device section (not a registered backend)");
    }
  }
  const auto it = config.backend_sections.find(backend);
  const YAML::Node section = it != config.backend_sections.end() ? it->second : YAML::Node();
  std::unique_ptr<device::Device> device = device::make_device(config.device_backend, section, g);
  device->configure();
  return device;
}

}  // namespace cdhd::master
