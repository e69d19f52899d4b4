// `cdhd workspace ...` (volumes, central boundaries, corner margins, orientation boxes,
// pictures) and `cdhd design` (differential evolution over the 14 design parameters).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/common/config_error.hpp"
#include "cdhd/common/deploy_paths.hpp"
#include "cdhd/common/version.hpp"
#include "cdhd/device/design.hpp"
#include "cdhd/device/workspace_model.hpp"
#include "commands.hpp"
#include "json_out.hpp"
#include "parse.hpp"

namespace cdhd::tool {
namespace {

using namespace cdhd::device;
constexpr double kDeg = std::numbers::pi / 180.0;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw common::Error(path, "cannot open for writing");
  f << text;
  if (!f) throw common::Error(path, "write failed");
}

// ---- shared options --------------------------------------------------------------------------
struct CommonArgs {
  std::string config = shipped_config("default.yaml");
  std::string params;  // P1..P14 instead of a config
  std::string wrench = "whole-hand";
  std::string criterion = "physical";
  double tilt = 15.0, roll = 15.0;  // deg
  std::string rho = "20,35";        // deg
  std::string centre;               // mm, default from the config
  int subdivisions = 16;
  double tolerance = 0.5;
  int samples = 16;
  int threads = 2;
};

void add_common(CLI::App* cmd, CommonArgs& a, bool volume_options) {
  cmd->add_option("-c,--config", a.config, "device config (YAML)")->check(CLI::ExistingFile);
  cmd->add_option("--params", a.params,
                  "P1..P14 (mm, docs/model.md §7 reading) instead of a config");
  cmd->add_option("--wrench-def", a.wrench, "wrench definition: whole-hand or paper")
      ->check(CLI::IsMember({"whole-hand", "paper"}));
  cmd->add_option("--criterion", a.criterion,
                  "full-workspace test: physical (all 18 cables in tension, the device) or "
                  "paper-active-only (signs of the 8 active entries of t0 only: a comparison with "
                  "the paper's Table II that lets passive cables push)")
      ->check(CLI::IsMember({"physical", "paper-active-only"}));
  cmd->add_option("--tilt", a.tilt, "useful box: ±tilt for θx, θy (deg)")
      ->check(finite_in(0.0, 89.0));
  cmd->add_option("--roll", a.roll, "useful box: ±roll for θz (deg)")->check(finite_in(0.0, 89.0));
  cmd->add_option("--rho", a.rho, "grasp range ρ min,max (deg)");
  cmd->add_option("--centre", a.centre, "workspace centre x,y,z (mm); default from the config");
  cmd->add_option("-j,--threads", a.threads, "threads")->check(CLI::Range(1, 64));
  if (volume_options) {
    cmd->add_option("-n,--subdivisions", a.subdivisions, "divisions per octahedron edge")
        ->check(CLI::Range(1, 256));
    cmd->add_option("-t,--tolerance", a.tolerance, "bisection tolerance (mm)")
        ->check(finite_in(1e-4, 1000.0));
    cmd->add_option("--samples", a.samples, "samples per ray before bisection (star-shape check)")
        ->check(CLI::Range(1, 10000));
  }
}

/// ±tilt, ±roll (deg) and ρ "min,max" (deg) as a box; errors name the option.
OrientationRanges box_from_args(double tilt, double roll, const std::string& rho_text) {
  const auto rho = parse_numbers(rho_text, 2, "--rho");
  OrientationRanges r =
      OrientationRanges::symmetric(tilt * kDeg, roll * kDeg, rho[0] * kDeg, rho[1] * kDeg);
  try {
    r.validate();
  } catch (const common::ConfigError& e) {
    throw common::ConfigError("--rho", e.what());
  }
  return r;
}

struct Context {
  Geometry g;
  WrenchDefinition def = WrenchDefinition::kWholeHand;
  WorkspaceCriterion criterion = WorkspaceCriterion::kPhysical;
  std::string wrench_name = "whole-hand";
  OrientationRanges ranges;
  Vec3 centre = Vec3::Zero();
  VolumeOptions vol;
};

Context make_context(const CommonArgs& a) {
  Context c;
  if (!a.params.empty()) {
    const auto p =
        parse_numbers(a.params, kDesignParameters, "--params", -kMaxLengthMm, kMaxLengthMm);
    DesignVector d{};
    std::copy(p.begin(), p.end(), d.begin());
    c.g = Geometry::make(spec_from_parameters(d, "params"));
  } else {
    c.g = load_geometry(a.config);
  }
  c.def = a.wrench == "paper" ? WrenchDefinition::kPaper : WrenchDefinition::kWholeHand;
  c.wrench_name = a.wrench;
  c.criterion = workspace_criterion_from_string(a.criterion);
  c.ranges = box_from_args(a.tilt, a.roll, a.rho);
  c.centre = c.g.spec().centre;
  if (!a.centre.empty()) {
    const auto x = parse_numbers(a.centre, 3, "--centre", -kMaxLengthMm, kMaxLengthMm);
    // Millimetres: a centre within 1 mm of the origin on every axis was given in metres.
    if (const std::string w = cdhd::common::millimetres_look_like_metres("--centre", x, 1.0);
        !w.empty()) {
      std::cerr << "cdhd workspace: warning: " << w << "\n";
    }
    c.centre = Vec3(x[0], x[1], x[2]);
  }
  VolumeOptions base;
  base.subdivisions = a.subdivisions;
  base.tolerance = a.tolerance;
  base.ray_samples = a.samples;
  base.threads = a.threads;
  c.vol = frame_volume_options(c.g, base);
  return c;
}

/// The keys every `cdhd workspace` output starts with: status, the criterion and the wrench
/// definition used.
Json header(const Context& c) {
  Json j;
  j["status"] = "ok";
  j["criterion"] = to_string(c.criterion);
  j["wrench_definition"] = c.wrench_name;
  return j;
}

Json geometry_json(const Geometry& g) {
  Json anchors = Json::array();
  for (int j = 0; j < 8; ++j) anchors.push_back(json_vec(g.anchor(j)));
  const auto& s = g.spec();
  Json o;
  o["name"] = s.name;
  o["frame_min_mm"] = json_vec(s.frame.min);
  o["frame_max_mm"] = json_vec(s.frame.max);
  o["anchors_mm"] = std::move(anchors);
  o["handle_length_mm"] = 2.0 * g.h();
  o["centre_mm"] = json_vec(s.centre);
  return o;
}

Json ranges_json(const OrientationRanges& r) {
  Json o;
  o["theta_lo_deg"] = json_vec(r.theta_lo, 1.0 / kDeg);
  o["theta_hi_deg"] = json_vec(r.theta_hi, 1.0 / kDeg);
  o["rho_deg"] = json_vec(Eigen::Vector2d(r.rho_lo, r.rho_hi), 1.0 / kDeg);
  return o;
}

Json volume_json(const VolumeResult& r, const VolumeOptions& o, const OrientationRanges& ranges) {
  Json gaps = Json::array();
  for (std::size_t i = 0; i < r.rays.size(); ++i) {
    const auto& ray = r.rays[i];
    if (!ray.march.gap) continue;
    Json g;
    g["ray"] = i;
    g["direction"] = json_vec(ray.dir);
    g["exit_mm"] = ray.march.exit;
    g["reentry_mm"] = ray.march.reentry;
    gaps.push_back(std::move(g));
  }
  Json j;
  j["ranges"] = ranges_json(ranges);
  j["centre_mm"] = json_vec(r.centre);
  j["centre_inside"] = r.centre_inside;
  j["volume_mm3"] = r.volume;
  j["volume_eq31_mm3"] = r.volume_polyhedron;
  j["subdivisions"] = o.subdivisions;
  j["tolerance_mm"] = o.tolerance;
  j["ray_samples"] = o.ray_samples;
  j["threads"] = o.threads;
  j["rays"] = r.rays.size();
  j["rays_at_frame"] = r.rays_at_limit;
  j["rays_with_gap"] = r.rays_with_gap;
  j["gaps"] = std::move(gaps);
  j["evaluations"] = r.evaluations;
  j["elapsed_s"] = r.seconds;
  return j;
}

Json corners_json(const CornerMargins& cm) {
  Json items = Json::array();
  for (std::size_t i = 0; i < cm.corners.size(); ++i) {
    const auto& m = cm.margins[i];
    Json c;
    c["theta_deg"] = json_vec(cm.corners[i].head<3>(), 1.0 / kDeg);
    c["rho_deg"] = cm.corners[i][3] / kDeg;
    c["margin"] = m.margin;
    c["status"] = to_string(m.status);
    c["weakest_cable"] = m.weakest_cable;
    items.push_back(std::move(c));
  }
  Json j;
  j["worst_margin"] = cm.worst();
  j["worst_corner"] = cm.worst_index();
  j["corners"] = std::move(items);
  return j;
}

Json boundaries_json(const CentralBoundaries& b) {
  // One object per coordinate; every number carries its unit in its own key.
  static const char* names[7] = {"x", "y", "z", "theta_x", "theta_y", "theta_z", "rho"};
  Json o;
  o["centre_inside"] = b.centre_inside;
  for (int k = 0; k < 7; ++k) {
    const double s = k < 3 ? 1.0 : 1.0 / kDeg;
    const std::string unit = k < 3 ? "_mm" : "_deg";
    const auto& ax = b.axes[static_cast<std::size_t>(k)];
    Json a;
    a["lower" + unit] = b.lower(k) * s;
    a["upper" + unit] = b.upper(k) * s;
    a["lower_at_limit"] = ax.lower.reached_limit;
    a["upper_at_limit"] = ax.upper.reached_limit;
    a["gap"] = ax.lower.gap || ax.upper.gap;
    o[names[k]] = std::move(a);
  }
  return o;
}

Json box_json(const OrientationBox& b) {
  const int w = b.limiting.worst_index();
  Json o;
  o["tilt_deg"] = b.tilt / kDeg;
  o["roll_deg"] = b.roll / kDeg;
  o["reached_search_limit"] = b.reached_limit;
  o["not_monotone"] = b.gap;
  if (w >= 0) {
    const auto& c = b.limiting.corners[static_cast<std::size_t>(w)];
    o["limiting_corner_theta_deg"] = json_vec(c.head<3>(), 1.0 / kDeg);
    o["limiting_corner_rho_deg"] = c[3] / kDeg;
    o["limiting_cable"] = b.limiting.margins[static_cast<std::size_t>(w)].weakest_cable;
    o["limiting_margin"] = b.limiting.worst();
  }
  return o;
}

Json boxes_json(const Context& c) {
  const double rl = c.ranges.rho_lo, rh = c.ranges.rho_hi;
  auto box = [&](double tilt_ratio, double roll_ratio) {
    return box_json(largest_orientation_box(c.g, c.centre, tilt_ratio, roll_ratio, rl, rh,
                                            0.01 * kDeg, 89.0 * kDeg, 36, c.def, c.criterion));
  };
  Json j;
  j["equal_tilt_and_roll"] = box(1.0, 1.0);
  j["tilt_only"] = box(1.0, 0.0);
  j["roll_only"] = box(0.0, 1.0);
  return j;
}

/// The centre pose: the centre, θ = 0, ρ = `rho_deg` (NaN: the middle of the config's range).
CentralBoundaries centre_boundaries(const Context& c, int threads,
                                    double rho_deg = std::numeric_limits<double>::quiet_NaN()) {
  Vec7 cp = centre_pose(c.g);
  cp.head<3>() = c.centre;
  if (std::isfinite(rho_deg)) cp[6] = rho_deg * kDeg;
  BoundaryOptions bo;
  bo.threads = threads;
  return full_central_boundaries(c.g, cp, bo, c.def, c.criterion);
}

// ---- pictures ------------------------------------------------------------------------------
std::string python_interpreter() {
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

void plot(const std::string& summary_json,
          const std::vector<std::pair<std::string, std::string>>& meshes,
          const std::string& out_prefix) {
  const std::string py = python_interpreter();
  const std::string script = cdhd::common::deploy_file("tools/plot_workspace.py");
  if (!std::filesystem::exists(script)) throw common::Error(script, "picture script not found");
  if (std::system((py + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) != 0) {
    throw common::Error(py,
                        "cannot import matplotlib: pictures need python3 with matplotlib "
                        "(Debian: apt-get install python3-matplotlib)");
  }
  std::string cmd =
      py + " '" + script + "' --summary '" + summary_json + "' --out '" + out_prefix + "'";
  for (const auto& [label, path] : meshes) cmd += " --mesh '" + label + "=" + path + "'";
  if (std::system(cmd.c_str()) != 0) throw common::Error(cmd, "picture script failed");
}

/// Marks a non-finite result as an error, prints `j` (stdout, or the file `path`) and sets
/// the exit code: kExitNonFinite for a non-finite number, else `code`.
void finish(Json& j, int code, const std::string& path = {}) {
  if (const std::string bad = mark_non_finite(j); !bad.empty()) {
    std::cerr << "error: " << bad << "\n";
    code = kExitNonFinite;
  }
  if (path.empty()) {
    std::cout << to_text(j) << "\n";
  } else {
    write_text(path, to_text(j) + "\n");
  }
  set_exit_code(code);
}

/// A centre outside: a warning on stderr and the status "centre-outside" (exit kExitNotOk).
void centre_outside(Json& j, const std::string& what) {
  std::cerr << "warning: " << what << "\n";
  j["status"] = "centre-outside";
  if (!j.contains("warnings")) j["warnings"] = Json::array();
  j["warnings"].push_back(what);
}

std::string describe(const Vec3& x) {
  std::ostringstream os;
  os << "(" << x.x() << ", " << x.y() << ", " << x.z() << ") mm";
  return os.str();
}

/// The warnings for a centre outside, one wording for every subcommand: `which` is "useful" or
/// "translational".
std::string centre_outside_volume(const Vec3& centre, const std::string& which) {
  return "the centre " + describe(centre) + " is outside the " + which +
         " workspace; volume 0 (see `cdhd workspace corners`)";
}

std::string centre_outside_full(const Vec3& centre, WorkspaceCriterion criterion) {
  return "the centre pose at " + describe(centre) + " is outside the full workspace (criterion " +
         to_string(criterion) + "); no central boundaries";
}

template <typename F>
void guarded(F&& f) {
  try {
    f();
  } catch (const common::ConfigError& e) {
    std::cerr << "cdhd: config error: " << e.what() << "\n";
    set_exit_code(kExitConfig);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    set_exit_code(kExitError);
  }
}

// ---- workspace subcommands -------------------------------------------------------------------
struct VolumeArgs {
  CommonArgs common;
  bool translational = false;
  std::string theta = "0,0,0";
  std::string json, csv, ply, png;
};

void run_volume(const VolumeArgs& a) {
  Context c = make_context(a.common);
  OrientationRanges r = c.ranges;
  if (a.translational) {
    const auto t = parse_numbers(a.theta, 3, "--theta", -179.0, 179.0);
    r = OrientationRanges::fixed(Vec3(t[0], t[1], t[2]) * kDeg, c.ranges.rho_lo, c.ranges.rho_hi);
  }
  const VolumeResult v = useful_volume(c.g, r, c.vol, c.centre, c.def, c.criterion);
  Json j = header(c);
  j["geometry"] = geometry_json(c.g);
  j["volume"] = volume_json(v, c.vol, r);
  if (!v.centre_inside) {
    centre_outside(j,
                   centre_outside_volume(c.centre, a.translational ? "translational" : "useful"));
  }
  if (!a.csv.empty()) write_boundary_csv(a.csv, v);
  if (!a.ply.empty() || !a.png.empty()) {
    const std::string ply = a.ply.empty() ? a.png + ".ply" : a.ply;
    write_boundary_ply(ply, v);
    if (!a.png.empty()) {
      // The picture's input has the report's shape: the geometry and the volume under its label.
      const std::string label = a.translational ? "translational" : "useful";
      const std::string summary = a.png + ".json";
      Json s = j;
      s[label] = std::move(s["volume"]);
      s.erase("volume");
      write_text(summary, to_text(s) + "\n");
      plot(summary, {{label, ply}}, a.png);
    }
  }
  finish(j, v.centre_inside ? kExitOk : kExitNotOk, a.json);
}

void run_report(const CommonArgs& ca, const std::string& out_dir, bool pictures) {
  Context c = make_context(ca);
  std::filesystem::create_directories(out_dir);
  const std::string base = out_dir + "/";
  const VolumeResult useful = useful_volume(c.g, c.ranges, c.vol, c.centre, c.def, c.criterion);
  const OrientationRanges tr =
      OrientationRanges::fixed(Vec3::Zero(), c.ranges.rho_lo, c.ranges.rho_hi);
  const VolumeResult trans = useful_volume(c.g, tr, c.vol, c.centre, c.def, c.criterion);
  write_boundary_csv(base + "useful.csv", useful);
  write_boundary_ply(base + "useful.ply", useful);
  write_boundary_csv(base + "translational.csv", trans);
  write_boundary_ply(base + "translational.ply", trans);
  const CentralBoundaries b = centre_boundaries(c, ca.threads);
  Json j = header(c);
  j["geometry"] = geometry_json(c.g);
  j["useful"] = volume_json(useful, c.vol, c.ranges);
  j["translational"] = volume_json(trans, c.vol, tr);
  j["corners"] = corners_json(corner_margins(c.g, c.centre, c.ranges, c.def, c.criterion));
  j["central_boundaries"] = boundaries_json(b);
  j["orientation_boxes"] = boxes_json(c);
  if (!useful.centre_inside) centre_outside(j, centre_outside_volume(c.centre, "useful"));
  if (!trans.centre_inside) centre_outside(j, centre_outside_volume(c.centre, "translational"));
  if (!b.centre_inside) centre_outside(j, centre_outside_full(c.centre, c.criterion));
  const bool inside = useful.centre_inside && trans.centre_inside && b.centre_inside;
  j["version"] = std::string(cdhd::common::version());
  finish(j, inside ? kExitOk : kExitNotOk, base + "summary.json");
  if (pictures) {
    plot(base + "summary.json",
         {{"translational", base + "translational.ply"}, {"useful", base + "useful.ply"}},
         base + "workspace");
  }
  std::cout << to_text(j) << "\n";
}

// ---- design ----------------------------------------------------------------------------------
struct DesignArgs {
  std::uint64_t seed = 1;
  int population = 0, generations = 300, restarts = 2, stall = 40, threads = 2;
  double time_limit = 600.0, max_handle = 0.0, min_margin = 0.0, tilt = 15.0, roll = 15.0;
  std::string rho = "20,35", first_stage = "box", strategy = "best1bin", out, name = "best_design";
  std::vector<std::string> init;
  int subdivisions = 6, samples = 8;
  double tolerance = 2.0;
  bool quiet = false;
};

void run_design(const DesignArgs& a) {
  DesignObjectiveOptions obj = DesignObjectiveOptions::coarse();
  obj.ranges = box_from_args(a.tilt, a.roll, a.rho);
  obj.first_stage = a.first_stage == "margin" ? FirstStage::kMargin : FirstStage::kBox;
  if (a.max_handle > 0.0) obj.max_handle_length = a.max_handle;
  obj.min_corner_margin = a.min_margin;
  obj.volume.subdivisions = a.subdivisions;
  obj.volume.tolerance = a.tolerance;
  obj.volume.ray_samples = a.samples;
  DeOptions de;
  de.seed = a.seed;
  de.population = a.population;
  de.generations = a.generations;
  de.restarts = a.restarts;
  de.stall_generations = a.stall;
  de.threads = a.threads;
  de.time_limit = a.time_limit;
  de.strategy = a.strategy == "rand1bin"              ? DeStrategy::kRand1Bin
                : a.strategy == "current-to-best1bin" ? DeStrategy::kCurrentToBest1Bin
                                                      : DeStrategy::kBest1Bin;
  if (!a.quiet) {
    de.progress = [](const DeProgress& p) {
      std::fprintf(stderr, "run %d gen %4d evals %8zu best %+.6f median %+.6f  %.0f s\n", p.restart,
                   p.generation, p.evaluations, p.best_cost, p.median_cost, p.seconds);
    };
  }
  std::vector<DesignVector> starts;
  for (const auto& path : a.init)
    starts.push_back(parameters_from_spec(load_geometry(path).spec()));
  const DesignOptimiserResult r = optimise_design(obj, de, DesignBounds::paper(), starts);
  GeometrySpec spec = spec_from_parameters(r.best, a.name);
  const Geometry g = Geometry::make(spec);
  std::ostringstream yaml;
  const OrientationRanges& box = obj.ranges;
  yaml << "# Design found by `cdhd design` (differential evolution, seed " << a.seed << ", "
       << r.search.evaluations << " evaluations, " << std::fixed << std::setprecision(0)
       << r.search.seconds << " s).\n# Target box: theta_x, theta_y +-" << a.tilt
       << " deg, theta_z +-" << a.roll << " deg, rho " << box.rho_lo / kDeg << "-"
       << box.rho_hi / kDeg << " deg";
  if (a.max_handle > 0.0) yaml << "; handle length 2h <= " << a.max_handle << " mm";
  if (a.min_margin > 0.0) yaml << "; worst-corner margin >= " << a.min_margin;
  yaml << ".\n# P1..P14:";
  yaml << std::setprecision(2);
  for (double p : r.best) yaml << ' ' << p;
  yaml << "\n" << geometry_to_yaml(spec);
  if (!a.out.empty()) write_text(a.out, yaml.str());
  Json j;
  j["status"] = "ok";
  // The optimiser always uses the physical criterion (all 18 cables in tension).
  j["criterion"] = to_string(WorkspaceCriterion::kPhysical);
  j["parameters_mm"] = json_vec(r.best);
  j["cost"] = r.score.cost;
  j["centre_inside_target_box"] = r.score.centre_inside;
  j["worst_corner_margin"] = r.score.centre_margin;
  j["box_scale"] = r.score.box_scale;
  j["useful_volume_coarse_mm3"] = r.score.volume;
  j["handle_length_mm"] = r.score.handle_length;
  j["conditioning"] = r.score.conditioning;
  j["evaluations"] = r.search.evaluations;
  j["generations"] = r.search.generations;
  j["runs"] = r.search.runs;
  j["stopped_by_time"] = r.search.stopped_by_time;
  j["elapsed_s"] = r.search.seconds;
  j["geometry"] = geometry_json(g);
  finish(j, kExitOk);
}

/// `cdhd design`: the 14 design parameters by differential evolution.
void add_design_command(CLI::App& app) {
  auto da = std::make_shared<DesignArgs>();
  auto* des =
      app.add_subcommand("design", "optimise the 14 design parameters (differential evolution)");
  des->add_option("--seed", da->seed, "random seed (the run is reproducible for a seed)");
  des->add_option("--population", da->population, "population size (0: 10 per parameter)")
      ->check(CLI::Range(0, 100000));
  des->add_option("--generations", da->generations, "generations per run")
      ->check(CLI::Range(1, 1000000));
  des->add_option("--restarts", da->restarts, "fresh populations after stagnation")
      ->check(CLI::Range(0, 1000));
  des->add_option("--stall", da->stall, "generations without improvement that end a run")
      ->check(CLI::Range(1, 1000000));
  des->add_option("--time-limit", da->time_limit, "wall-time bound (s), 0 = none")
      ->check(finite_in(0.0, 1e7));
  des->add_option("-j,--threads", da->threads, "threads")->check(CLI::Range(1, 64));
  des->add_option("--max-handle", da->max_handle, "bound on the handle length 2h (mm), 0 = none")
      ->check(finite_in(0.0, 1e4));
  des->add_option("--min-margin", da->min_margin,
                  "required worst-corner margin at the centre before volume counts")
      ->check(finite_in(0.0, 1.0));
  des->add_option("--tilt", da->tilt, "target box ±tilt θx, θy (deg)")->check(finite_in(0.0, 89.0));
  des->add_option("--roll", da->roll, "target box ±roll θz (deg)")->check(finite_in(0.0, 89.0));
  des->add_option("--rho", da->rho, "grasp range min,max (deg)");
  des->add_option("--first-stage", da->first_stage,
                  "stage-1 objective: box (largest box scale) or margin")
      ->check(CLI::IsMember({"box", "margin"}));
  des->add_option("--strategy", da->strategy, "DE strategy")
      ->check(CLI::IsMember({"best1bin", "rand1bin", "current-to-best1bin"}));
  des->add_option("--init", da->init, "seed the population with these configs (repeatable)")
      ->check(CLI::ExistingFile);
  des->add_option("-n,--subdivisions", da->subdivisions, "objective volume: divisions per edge")
      ->check(CLI::Range(1, 64));
  des->add_option("-t,--tolerance", da->tolerance, "objective volume: bisection tolerance (mm)")
      ->check(finite_in(1e-4, 1000.0));
  des->add_option("--samples", da->samples, "objective volume: samples per ray")
      ->check(CLI::Range(1, 1000));
  des->add_option("-o,--out", da->out, "write the best design as a YAML config");
  des->add_option("--name", da->name, "name of the design in the YAML");
  des->add_flag("-q,--quiet", da->quiet, "no progress output");
  des->callback([da] { guarded([&] { run_design(*da); }); });
}

}  // namespace

void add_workspace_commands(CLI::App& app) {
  auto* ws = app.add_subcommand("workspace", "workspace volumes, boundaries, margins and pictures");
  ws->require_subcommand(1);

  auto va = std::make_shared<VolumeArgs>();
  auto* vol = ws->add_subcommand(
      "volume", "useful (or translational) workspace volume, octahedron rays (eq. 31)");
  add_common(vol, va->common, true);
  vol->add_flag("--translational", va->translational,
                "fixed orientation (--theta) over the ρ range instead of the box");
  vol->add_option("--theta", va->theta, "fixed orientation θx,θy,θz (deg) for --translational");
  vol->add_option("--json", va->json, "write the JSON summary here instead of stdout");
  vol->add_option("--csv", va->csv, "boundary points (CSV)");
  vol->add_option("--ply", va->ply, "boundary mesh (PLY)");
  vol->add_option("--png", va->png, "picture prefix: PREFIX_footprint.png, PREFIX_3d.png");
  vol->callback([va] { guarded([&] { run_volume(*va); }); });

  auto ba = std::make_shared<CommonArgs>();
  auto centre_rho = std::make_shared<double>(std::numeric_limits<double>::quiet_NaN());
  auto* bnd = ws->add_subcommand("boundaries",
                                 "central boundaries of the full workspace along each coordinate");
  add_common(bnd, *ba, false);
  bnd->add_option("--centre-rho", *centre_rho,
                  "ρ of the centre pose (deg); default: the middle of the config's ρ range")
      ->check(finite_in(0.5, 89.5));
  bnd->callback([ba, centre_rho] {
    guarded([&] {
      const Context c = make_context(*ba);
      const auto b = centre_boundaries(c, ba->threads, *centre_rho);
      Json j = header(c);
      Vec7 cp = b.centre;
      cp.tail<4>() /= kDeg;
      j["centre_pose_mm_deg"] = json_vec(cp);
      j.update(boundaries_json(b));
      if (!b.centre_inside) {
        centre_outside(j, centre_outside_full(c.centre, c.criterion));
      }
      finish(j, b.centre_inside ? kExitOk : kExitNotOk);
    });
  });

  auto ca = std::make_shared<CommonArgs>();
  auto* cor =
      ws->add_subcommand("corners", "full-workspace margin at the corners of the useful box");
  add_common(cor, *ca, false);
  cor->callback([ca] {
    guarded([&] {
      const Context c = make_context(*ca);
      Json j = header(c);
      j["centre_mm"] = json_vec(c.centre);
      j.update(corners_json(corner_margins(c.g, c.centre, c.ranges, c.def, c.criterion)));
      finish(j, kExitOk);
    });
  });

  auto xa = std::make_shared<CommonArgs>();
  auto* box = ws->add_subcommand(
      "box", "largest symmetric orientation box at the centre and what limits it");
  add_common(box, *xa, false);
  box->callback([xa] {
    guarded([&] {
      const Context c = make_context(*xa);
      Json j = header(c);
      j["centre_mm"] = json_vec(c.centre);
      j.update(boxes_json(c));
      finish(j, kExitOk);
    });
  });

  auto ra = std::make_shared<CommonArgs>();
  auto out_dir = std::make_shared<std::string>("workspace-report");
  auto no_pictures = std::make_shared<bool>(false);
  auto* rep = ws->add_subcommand(
      "report", "everything: volumes, meshes, boundaries, corners, boxes, pictures");
  add_common(rep, *ra, true);
  rep->add_option("-o,--out", *out_dir, "output directory");
  rep->add_flag("--no-pictures", *no_pictures, "skip the PNG pictures");
  rep->callback(
      [ra, out_dir, no_pictures] { guarded([&] { run_report(*ra, *out_dir, !*no_pictures); }); });

  add_design_command(app);
}

}  // namespace cdhd::tool
