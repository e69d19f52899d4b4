// `cdhd workspace ...` (volumes, central boundaries, corner margins, orientation boxes,
// pictures) and `cdhd design` (differential evolution over the 14 design parameters).
#include <CLI/CLI.hpp>
#include "cdhd/common/deploy_paths.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdhd/device/design.hpp"
#include "cdhd/device/workspace_model.hpp"
#include "commands.hpp"
#include "parse.hpp"

namespace cdhd::tool {
namespace {

using namespace cdhd::device;
constexpr double kDeg = std::numbers::pi / 180.0;

// ---- small JSON writer (objects and arrays built as text) -----------------------------------
std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}
std::string jstr(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}
std::string jbool(bool b) { return b ? "true" : "false"; }
template <typename V>
std::string jvec(const V& v, double scale = 1.0) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(v.size()); ++i) s += (i ? ", " : "") + jnum(v[i] * scale);
  return s + "]";
}
std::string jarr(const std::vector<std::string>& items) {
  std::string s = "[";
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + items[i];
  return s + "]";
}
class JObj {
 public:
  JObj& add(const std::string& k, const std::string& json_value) {
    items_.push_back(jstr(k) + ": " + json_value);
    return *this;
  }
  [[nodiscard]] std::string str(int indent = 0) const {
    if (items_.empty()) return "{}";
    const std::string pad(static_cast<std::size_t>(indent + 2), ' ');
    std::string s = "{\n";
    for (std::size_t i = 0; i < items_.size(); ++i) s += pad + items_[i] + (i + 1 < items_.size() ? ",\n" : "\n");
    return s + std::string(static_cast<std::size_t>(indent), ' ') + "}";
  }

 private:
  std::vector<std::string> items_;
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << text;
  if (!f) throw std::runtime_error(path + ": write failed");
}

// ---- shared options --------------------------------------------------------------------------
struct CommonArgs {
  std::string config = shipped_config("default.yaml");
  std::string params;          // P1..P14 instead of a config
  std::string wrench = "whole-hand";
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
  cmd->add_option("--params", a.params, "P1..P14 (mm, MODEL.md §7 reading) instead of a config");
  cmd->add_option("--wrench-def", a.wrench, "wrench definition: whole-hand or paper")
      ->check(CLI::IsMember({"whole-hand", "paper"}));
  cmd->add_option("--tilt", a.tilt, "useful box: ±tilt for θx, θy (deg)")->check(CLI::Range(0.0, 89.0));
  cmd->add_option("--roll", a.roll, "useful box: ±roll for θz (deg)")->check(CLI::Range(0.0, 89.0));
  cmd->add_option("--rho", a.rho, "grasp range ρ min,max (deg)");
  cmd->add_option("--centre", a.centre, "workspace centre x,y,z (mm); default from the config");
  cmd->add_option("-j,--threads", a.threads, "threads")->check(CLI::Range(1, 64));
  if (volume_options) {
    cmd->add_option("-n,--subdivisions", a.subdivisions, "divisions per octahedron edge")->check(CLI::Range(1, 256));
    cmd->add_option("-t,--tolerance", a.tolerance, "bisection tolerance (mm)")->check(CLI::PositiveNumber);
    cmd->add_option("--samples", a.samples, "samples per ray before bisection (star-shape check)")
        ->check(CLI::Range(1, 10000));
  }
}

struct Context {
  Geometry g;
  WrenchDefinition def = WrenchDefinition::kWholeHand;
  OrientationRanges ranges;
  Vec3 centre = Vec3::Zero();
  VolumeOptions vol;
};

Context make_context(const CommonArgs& a) {
  Context c;
  if (!a.params.empty()) {
    const auto p = parse_numbers(a.params, kDesignParameters, "--params");
    DesignVector d{};
    std::copy(p.begin(), p.end(), d.begin());
    c.g = Geometry::make(spec_from_parameters(d, "params"));
  } else {
    c.g = load_geometry(a.config);
  }
  c.def = a.wrench == "paper" ? WrenchDefinition::kPaper : WrenchDefinition::kWholeHand;
  const auto rho = parse_numbers(a.rho, 2, "--rho");
  c.ranges = OrientationRanges::symmetric(a.tilt * kDeg, a.roll * kDeg, rho[0] * kDeg, rho[1] * kDeg);
  c.ranges.validate();
  c.centre = c.g.spec().centre;
  if (!a.centre.empty()) {
    const auto x = parse_numbers(a.centre, 3, "--centre");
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

std::string geometry_json(const Geometry& g) {
  std::vector<std::string> anchors;
  for (int j = 0; j < 8; ++j) anchors.push_back(jvec(g.anchor(j)));
  const auto& s = g.spec();
  return JObj()
      .add("name", jstr(s.name))
      .add("frame_min", jvec(s.frame.min))
      .add("frame_max", jvec(s.frame.max))
      .add("anchors", jarr(anchors))
      .add("handle_length", jnum(2.0 * g.h()))
      .add("centre", jvec(s.centre))
      .str(2);
}

std::string ranges_json(const OrientationRanges& r) {
  return JObj()
      .add("theta_lo_deg", jvec(r.theta_lo, 1.0 / kDeg))
      .add("theta_hi_deg", jvec(r.theta_hi, 1.0 / kDeg))
      .add("rho_deg", jvec(Eigen::Vector2d(r.rho_lo, r.rho_hi), 1.0 / kDeg))
      .str(4);
}

std::string volume_json(const VolumeResult& r, const VolumeOptions& o, const OrientationRanges& ranges) {
  std::vector<std::string> gaps;
  for (std::size_t i = 0; i < r.rays.size(); ++i) {
    const auto& ray = r.rays[i];
    if (!ray.march.gap) continue;
    gaps.push_back(JObj()
                       .add("ray", std::to_string(i))
                       .add("direction", jvec(ray.dir))
                       .add("exit_mm", jnum(ray.march.exit))
                       .add("reentry_mm", jnum(ray.march.reentry))
                       .str(6));
  }
  return JObj()
      .add("ranges", ranges_json(ranges))
      .add("centre", jvec(r.centre))
      .add("centre_inside", jbool(r.centre_inside))
      .add("volume_mm3", jnum(r.volume))
      .add("volume_eq31_mm3", jnum(r.volume_polyhedron))
      .add("subdivisions", std::to_string(o.subdivisions))
      .add("tolerance_mm", jnum(o.tolerance))
      .add("ray_samples", std::to_string(o.ray_samples))
      .add("threads", std::to_string(o.threads))
      .add("rays", std::to_string(r.rays.size()))
      .add("rays_at_frame", std::to_string(r.rays_at_limit))
      .add("rays_with_gap", std::to_string(r.rays_with_gap))
      .add("gaps", jarr(gaps))
      .add("evaluations", std::to_string(r.evaluations))
      .add("seconds", jnum(r.seconds))
      .str(2);
}

std::string corners_json(const CornerMargins& cm) {
  std::vector<std::string> items;
  for (std::size_t i = 0; i < cm.corners.size(); ++i) {
    const auto& m = cm.margins[i];
    items.push_back(JObj()
                        .add("theta_deg", jvec(cm.corners[i].head<3>(), 1.0 / kDeg))
                        .add("rho_deg", jnum(cm.corners[i][3] / kDeg))
                        .add("margin", jnum(m.margin))
                        .add("status", jstr(to_string(m.status)))
                        .add("weakest_cable", std::to_string(m.weakest_cable))
                        .str(6));
  }
  const int w = cm.worst_index();
  return JObj()
      .add("worst_margin", jnum(cm.worst()))
      .add("worst_corner", std::to_string(w))
      .add("corners", jarr(items))
      .str(2);
}

std::string boundaries_json(const CentralBoundaries& b) {
  static const char* names[7] = {"x_mm", "y_mm", "z_mm", "theta_x_deg", "theta_y_deg", "theta_z_deg", "rho_deg"};
  JObj o;
  o.add("centre_inside", jbool(b.centre_inside));
  for (int k = 0; k < 7; ++k) {
    const double s = k < 3 ? 1.0 : 1.0 / kDeg;
    const auto& ax = b.axes[static_cast<std::size_t>(k)];
    o.add(names[k], JObj()
                        .add("lower", jnum(b.lower(k) * s))
                        .add("upper", jnum(b.upper(k) * s))
                        .add("lower_at_limit", jbool(ax.lower.reached_limit))
                        .add("upper_at_limit", jbool(ax.upper.reached_limit))
                        .add("gap", jbool(ax.lower.gap || ax.upper.gap))
                        .str(4));
  }
  return o.str(2);
}

std::string box_json(const OrientationBox& b) {
  const int w = b.limiting.worst_index();
  JObj o;
  o.add("tilt_deg", jnum(b.tilt / kDeg)).add("roll_deg", jnum(b.roll / kDeg));
  o.add("reached_search_limit", jbool(b.reached_limit)).add("not_monotone", jbool(b.gap));
  if (w >= 0) {
    const auto& c = b.limiting.corners[static_cast<std::size_t>(w)];
    o.add("limiting_corner_theta_deg", jvec(c.head<3>(), 1.0 / kDeg))
        .add("limiting_corner_rho_deg", jnum(c[3] / kDeg))
        .add("limiting_cable", std::to_string(b.limiting.margins[static_cast<std::size_t>(w)].weakest_cable))
        .add("limiting_margin", jnum(b.limiting.worst()));
  }
  return o.str(4);
}

std::string boxes_json(const Context& c) {
  const double rl = c.ranges.rho_lo, rh = c.ranges.rho_hi;
  const auto cube = largest_orientation_box(c.g, c.centre, 1.0, 1.0, rl, rh, 0.01 * kDeg, 89.0 * kDeg, 36, c.def);
  const auto tilt = largest_orientation_box(c.g, c.centre, 1.0, 0.0, rl, rh, 0.01 * kDeg, 89.0 * kDeg, 36, c.def);
  const auto roll = largest_orientation_box(c.g, c.centre, 0.0, 1.0, rl, rh, 0.01 * kDeg, 89.0 * kDeg, 36, c.def);
  return JObj()
      .add("equal_tilt_and_roll", box_json(cube))
      .add("tilt_only", box_json(tilt))
      .add("roll_only", box_json(roll))
      .str(2);
}

// ---- pictures ------------------------------------------------------------------------------
std::string python_interpreter() {
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

void plot(const std::string& summary_json, const std::vector<std::pair<std::string, std::string>>& meshes,
          const std::string& out_prefix) {
  const std::string py = python_interpreter();
  const std::string script = cdhd::common::deploy_file("tools/plot_workspace.py");
  if (!std::filesystem::exists(script)) throw std::runtime_error("picture script not found: " + script);
  if (std::system((py + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) != 0) {
    throw std::runtime_error("pictures need python3 with matplotlib (Debian: apt-get install python3-matplotlib); " +
                             py + " cannot import matplotlib");
  }
  std::string cmd = py + " '" + script + "' --summary '" + summary_json + "' --out '" + out_prefix + "'";
  for (const auto& [label, path] : meshes) cmd += " --mesh '" + label + "=" + path + "'";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("picture script failed: " + cmd);
}

void emit(const std::string& json, const std::string& path) {
  if (path.empty()) {
    std::cout << json << "\n";
  } else {
    write_text(path, json + "\n");
  }
}

template <typename F>
void guarded(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    set_exit_code(1);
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
    const auto t = parse_numbers(a.theta, 3, "--theta");
    r = OrientationRanges::fixed(Vec3(t[0], t[1], t[2]) * kDeg, c.ranges.rho_lo, c.ranges.rho_hi);
  }
  const VolumeResult v = useful_volume(c.g, r, c.vol, c.centre, c.def);
  if (!v.centre_inside) {
    std::cerr << "warning: the centre " << c.centre.transpose()
              << " is outside this workspace; volume 0 (see `cdhd workspace corners`)\n";
  }
  if (!a.csv.empty()) write_boundary_csv(a.csv, v);
  if (!a.ply.empty() || !a.png.empty()) {
    const std::string ply = a.ply.empty() ? a.png + ".ply" : a.ply;
    write_boundary_ply(ply, v);
    if (!a.png.empty()) {
      const std::string summary = a.png + ".json";
      write_text(summary, JObj().add("geometry", geometry_json(c.g)).str() + "\n");
      plot(summary, {{a.translational ? "translational" : "useful", ply}}, a.png);
    }
  }
  emit(JObj().add("geometry", geometry_json(c.g)).add("volume", volume_json(v, c.vol, r)).str(), a.json);
}

void run_report(const CommonArgs& ca, const std::string& out_dir, bool pictures) {
  Context c = make_context(ca);
  std::filesystem::create_directories(out_dir);
  const std::string base = out_dir + "/";
  const VolumeResult useful = useful_volume(c.g, c.ranges, c.vol, c.centre, c.def);
  const OrientationRanges tr = OrientationRanges::fixed(Vec3::Zero(), c.ranges.rho_lo, c.ranges.rho_hi);
  const VolumeResult trans = useful_volume(c.g, tr, c.vol, c.centre, c.def);
  write_boundary_csv(base + "useful.csv", useful);
  write_boundary_ply(base + "useful.ply", useful);
  write_boundary_csv(base + "translational.csv", trans);
  write_boundary_ply(base + "translational.ply", trans);
  Vec7 cp = centre_pose(c.g);
  cp.head<3>() = c.centre;
  BoundaryOptions bo;
  bo.threads = ca.threads;
  const CentralBoundaries b = full_central_boundaries(c.g, cp, bo, c.def);
  const std::string json = JObj()
                               .add("geometry", geometry_json(c.g))
                               .add("useful", volume_json(useful, c.vol, c.ranges))
                               .add("translational", volume_json(trans, c.vol, tr))
                               .add("corners", corners_json(corner_margins(c.g, c.centre, c.ranges, c.def)))
                               .add("central_boundaries", boundaries_json(b))
                               .add("orientation_boxes", boxes_json(c))
                               .str();
  write_text(base + "summary.json", json + "\n");
  if (pictures) plot(base + "summary.json", {{"translational", base + "translational.ply"}, {"useful", base + "useful.ply"}}, base + "workspace");
  std::cout << json << "\n";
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
  const auto rho = parse_numbers(a.rho, 2, "--rho");
  obj.ranges = OrientationRanges::symmetric(a.tilt * kDeg, a.roll * kDeg, rho[0] * kDeg, rho[1] * kDeg);
  obj.ranges.validate();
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
  de.strategy = a.strategy == "rand1bin"    ? DeStrategy::kRand1Bin
                : a.strategy == "current-to-best1bin" ? DeStrategy::kCurrentToBest1Bin
                                                : DeStrategy::kBest1Bin;
  if (!a.quiet) {
    de.progress = [](const DeProgress& p) {
      std::fprintf(stderr, "run %d gen %4d evals %8zu best %+.6f median %+.6f  %.0f s\n", p.restart, p.generation,
                   p.evaluations, p.best_cost, p.median_cost, p.seconds);
    };
  }
  std::vector<DesignVector> starts;
  for (const auto& path : a.init) starts.push_back(parameters_from_spec(load_geometry(path).spec()));
  const DesignOptimiserResult r = optimise_design(obj, de, DesignBounds::paper(), starts);
  GeometrySpec spec = spec_from_parameters(r.best, a.name);
  const Geometry g = Geometry::make(spec);
  std::ostringstream yaml;
  yaml << "# Design found by `cdhd design` (differential evolution, seed " << a.seed << ", "
       << r.search.evaluations << " evaluations, " << std::fixed << std::setprecision(0) << r.search.seconds
       << " s).\n# Target box: theta_x, theta_y +-" << a.tilt << " deg, theta_z +-" << a.roll << " deg, rho "
       << rho[0] << "-" << rho[1] << " deg";
  if (a.max_handle > 0.0) yaml << "; handle length 2h <= " << a.max_handle << " mm";
  if (a.min_margin > 0.0) yaml << "; worst-corner margin >= " << a.min_margin;
  yaml << ".\n# P1..P14:";
  yaml << std::setprecision(2);
  for (double p : r.best) yaml << ' ' << p;
  yaml << "\n" << geometry_to_yaml(spec);
  if (!a.out.empty()) write_text(a.out, yaml.str());
  std::vector<std::string> params;
  for (double p : r.best) params.push_back(jnum(p));
  const std::string json =
      JObj()
          .add("parameters", jarr(params))
          .add("cost", jnum(r.score.cost))
          .add("centre_inside_target_box", jbool(r.score.centre_inside))
          .add("worst_corner_margin", jnum(r.score.centre_margin))
          .add("box_scale", jnum(r.score.box_scale))
          .add("useful_volume_coarse_mm3", jnum(r.score.volume))
          .add("handle_length_mm", jnum(r.score.handle_length))
          .add("conditioning", jnum(r.score.conditioning))
          .add("evaluations", std::to_string(r.search.evaluations))
          .add("generations", std::to_string(r.search.generations))
          .add("runs", std::to_string(r.search.runs))
          .add("stopped_by_time", jbool(r.search.stopped_by_time))
          .add("seconds", jnum(r.search.seconds))
          .add("geometry", geometry_json(g))
          .str();
  std::cout << json << "\n";
}

}  // namespace

void add_workspace_commands(CLI::App& app) {
  auto* ws = app.add_subcommand("workspace", "workspace volumes, boundaries, margins and pictures");
  ws->require_subcommand(1);

  auto va = std::make_shared<VolumeArgs>();
  auto* vol = ws->add_subcommand("volume", "useful (or translational) workspace volume, octahedron rays (eq. 31)");
  add_common(vol, va->common, true);
  vol->add_flag("--translational", va->translational, "fixed orientation (--theta) over the ρ range instead of the box");
  vol->add_option("--theta", va->theta, "fixed orientation θx,θy,θz (deg) for --translational");
  vol->add_option("--json", va->json, "write the JSON summary here instead of stdout");
  vol->add_option("--csv", va->csv, "boundary points (CSV)");
  vol->add_option("--ply", va->ply, "boundary mesh (PLY)");
  vol->add_option("--png", va->png, "picture prefix: PREFIX_footprint.png, PREFIX_3d.png");
  vol->callback([va] { guarded([&] { run_volume(*va); }); });

  auto ba = std::make_shared<CommonArgs>();
  auto* bnd = ws->add_subcommand("boundaries", "central boundaries of the full workspace along each coordinate");
  add_common(bnd, *ba, false);
  bnd->callback([ba] {
    guarded([&] {
      const Context c = make_context(*ba);
      Vec7 cp = centre_pose(c.g);
      cp.head<3>() = c.centre;
      BoundaryOptions bo;
      bo.threads = ba->threads;
      const auto b = full_central_boundaries(c.g, cp, bo, c.def);
      if (!b.centre_inside) {
        std::cerr << "error: the centre pose is outside the full workspace\n";
        set_exit_code(2);
      }
      std::cout << boundaries_json(b) << "\n";
    });
  });

  auto ca = std::make_shared<CommonArgs>();
  auto* cor = ws->add_subcommand("corners", "full-workspace margin at the corners of the useful box");
  add_common(cor, *ca, false);
  cor->callback([ca] {
    guarded([&] {
      const Context c = make_context(*ca);
      std::cout << corners_json(corner_margins(c.g, c.centre, c.ranges, c.def)) << "\n";
    });
  });

  auto xa = std::make_shared<CommonArgs>();
  auto* box = ws->add_subcommand("box", "largest symmetric orientation box at the centre and what limits it");
  add_common(box, *xa, false);
  box->callback([xa] { guarded([&] { std::cout << boxes_json(make_context(*xa)) << "\n"; }); });

  auto ra = std::make_shared<CommonArgs>();
  auto out_dir = std::make_shared<std::string>("workspace-report");
  auto no_pictures = std::make_shared<bool>(false);
  auto* rep = ws->add_subcommand("report", "everything: volumes, meshes, boundaries, corners, boxes, pictures");
  add_common(rep, *ra, true);
  rep->add_option("-o,--out", *out_dir, "output directory");
  rep->add_flag("--no-pictures", *no_pictures, "skip the PNG pictures");
  rep->callback([ra, out_dir, no_pictures] { guarded([&] { run_report(*ra, *out_dir, !*no_pictures); }); });

  auto da = std::make_shared<DesignArgs>();
  auto* des = app.add_subcommand("design", "optimise the 14 design parameters (differential evolution)");
  des->add_option("--seed", da->seed, "random seed (the run is reproducible for a seed)");
  des->add_option("--population", da->population, "population size (0: 10 per parameter)");
  des->add_option("--generations", da->generations, "generations per run")->check(CLI::PositiveNumber);
  des->add_option("--restarts", da->restarts, "fresh populations after stagnation")->check(CLI::NonNegativeNumber);
  des->add_option("--stall", da->stall, "generations without improvement that end a run")->check(CLI::PositiveNumber);
  des->add_option("--time-limit", da->time_limit, "wall-time bound (s), 0 = none")->check(CLI::NonNegativeNumber);
  des->add_option("-j,--threads", da->threads, "threads")->check(CLI::Range(1, 64));
  des->add_option("--max-handle", da->max_handle, "bound on the handle length 2h (mm), 0 = none")
      ->check(CLI::NonNegativeNumber);
  des->add_option("--min-margin", da->min_margin, "required worst-corner margin at the centre before volume counts")
      ->check(CLI::Range(0.0, 1.0));
  des->add_option("--tilt", da->tilt, "target box ±tilt θx, θy (deg)")->check(CLI::Range(0.0, 89.0));
  des->add_option("--roll", da->roll, "target box ±roll θz (deg)")->check(CLI::Range(0.0, 89.0));
  des->add_option("--rho", da->rho, "grasp range min,max (deg)");
  des->add_option("--first-stage", da->first_stage, "stage-1 objective: box (largest box scale) or margin")
      ->check(CLI::IsMember({"box", "margin"}));
  des->add_option("--strategy", da->strategy, "DE strategy")
      ->check(CLI::IsMember({"best1bin", "rand1bin", "current-to-best1bin"}));
  des->add_option("--init", da->init, "seed the population with these configs (repeatable)")->check(CLI::ExistingFile);
  des->add_option("-n,--subdivisions", da->subdivisions, "objective volume: divisions per edge")->check(CLI::Range(1, 64));
  des->add_option("-t,--tolerance", da->tolerance, "objective volume: bisection tolerance (mm)")->check(CLI::PositiveNumber);
  des->add_option("--samples", da->samples, "objective volume: samples per ray")->check(CLI::Range(1, 1000));
  des->add_option("-o,--out", da->out, "write the best design as a YAML config");
  des->add_option("--name", da->name, "name of the design in the YAML");
  des->add_flag("-q,--quiet", da->quiet, "no progress output");
  des->callback([da] { guarded([&] { run_design(*da); }); });
}

}  // namespace cdhd::tool
