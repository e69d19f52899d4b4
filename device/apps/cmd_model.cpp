// `cdhd model`: IPK, statics and tension distribution for one pose (and wrench), or DPK for
// one set of cable lengths, printed as JSON. `cdhd demo`: a pose sweep.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdhd/common/cli_checks.hpp"
#include "cdhd/device/model.hpp"
#include "commands.hpp"
#include "json_out.hpp"
#include "parse.hpp"

namespace cdhd::tool {
namespace {

using namespace cdhd::device;
constexpr double kDeg = std::numbers::pi / 180.0;
int g_exit_code = 0;

Json geometry_json(const Geometry& g) {
  Json frame = Json::array();
  for (int i = 0; i < 8; ++i) frame.push_back(json_vec(g.anchor(i)));
  const auto& p = g.spec().passive;
  Json j;
  j["name"] = g.spec().name;
  j["frame_points_mm"] = std::move(frame);
  j["passive_mm"] = {{"l9", p.l9},   {"l11", p.l11}, {"l13", p.l13},
                     {"l14", p.l14}, {"l16", p.l16}, {"l17", p.l17}};
  j["finger_radius_mm"] = g.m();
  j["half_handle_h_mm"] = g.h();
  j["t_min_N"] = g.t_min();
  j["t_max_N"] = g.t_max();
  return j;
}

// Below these, millimetre values look like metres (a warning on stderr, not an error): a
// cable length of a few mm, or a position within 1 mm of the origin on every axis.
constexpr double kPlausibleLengthMm = 5.0;
constexpr double kPlausiblePositionMm = 1.0;

void warn_unit(const std::string& warning) {
  if (!warning.empty()) std::cerr << "cdhd model: warning: " << warning << "\n";
}

/// A pose option: x, y, z within ±kMaxLengthMm, angles within ±360°.
std::vector<double> parse_pose(const std::string& text, const std::string& option) {
  auto v = parse_numbers(text, 7, option, -kMaxLengthMm, kMaxLengthMm);
  warn_unit(cdhd::common::millimetres_look_like_metres(
      option + " x,y,z", std::span<const double>(v.data(), 3), kPlausiblePositionMm));
  for (int i = 3; i < 7; ++i) {
    if (std::abs(v[static_cast<std::size_t>(i)]) > 360.0) {
      throw common::ConfigError(option, "angle " + std::to_string(v[static_cast<std::size_t>(i)]) +
                                            " deg is out of range [-360, 360]");
    }
  }
  return v;
}

Vec7 pose_from_user(const std::vector<double>& v) {
  Vec7 p;
  for (int i = 0; i < 7; ++i) p[i] = i < 3 ? v[i] : v[i] * kDeg;
  return p;
}

Vec7 pose_to_user(const Vec7& p) {
  Vec7 v = p;
  v.tail<4>() /= kDeg;
  return v;
}

struct ModelArgs {
  std::string config = shipped_config("default.yaml");
  std::string pose, wrench = "0,0,0,0,0,0,0", lengths, guess, definition = "whole-hand";
  // A least-squares DPK with a larger residual says the lengths do not fit this design (the
  // master's loop.max_dpk_residual_mm has the same default).
  double max_residual_mm = 0.5;
};

int run_model(const ModelArgs& a) {
  const Geometry g = load_geometry(a.config);
  const WrenchDefinition def =
      a.definition == "paper" ? WrenchDefinition::kPaper : WrenchDefinition::kWholeHand;
  Json j;
  j["geometry"] = geometry_json(g);
  j["wrench_definition"] = a.definition;
  int code = kExitOk;
  if (!a.lengths.empty()) {
    const auto v = parse_numbers(a.lengths, 8, "--lengths", 0.0, kMaxLengthMm);
    warn_unit(cdhd::common::millimetres_look_like_metres("--lengths", v, kPlausibleLengthMm));
    const Vec8 q = Eigen::Map<const Vec8>(v.data());
    DpkResult r;
    DpkOptions opt;
    opt.wrench = def;
    const Status s = a.guess.empty()
                         ? dpk_cold(g, q, opt, r)
                         : dpk(g, q, pose_from_user(parse_pose(a.guess, "--guess")), opt, r);
    j["lengths_mm"] = json_vec(q);
    Json d;
    d["status"] = to_string(s);
    d["start"] = a.guess.empty() ? "cold" : "warm";
    d["pose_mm_deg"] = json_vec(pose_to_user(r.p));
    d["converged"] = r.converged;
    d["iterations"] = r.iterations;
    d["residual_mm"] = r.residual;
    d["max_residual_mm"] = a.max_residual_mm;
    code = s == Status::kOk ? kExitOk : kExitNotOk;
    if (s == Status::kOk && !(r.residual <= a.max_residual_mm)) {
      // Converged to the best fit, but no pose of this design has these lengths.
      d["status"] = "inconsistent";
      std::ostringstream why;
      why << "the lengths do not fit this design: least-squares residual " << r.residual << " mm > "
          << a.max_residual_mm << " mm (lengths of another design or a wrong "
          << "reading?)";
      d["error"] = why.str();
      code = kExitNotOk;
    }
    j["dpk"] = std::move(d);
  } else {
    const Vec7 p = pose_from_user(parse_pose(a.pose, "--pose"));
    const auto fv = parse_numbers(a.wrench, 7, "--wrench");
    const Vec7 f = Eigen::Map<const Vec7>(fv.data());
    StaticsData d;
    const Status s = statics(g, p, def, d);
    j["pose_mm_deg"] = json_vec(pose_to_user(p));
    j["status"] = to_string(s);
    if (s == Status::kOk || s == Status::kSingular) {
      j["lengths_mm"] = json_vec(d.kin.q);
      Json points;
      for (int i = 0; i < 6; ++i)
        points["C" + std::to_string(i + 1)] = json_vec(d.kin.world.col(i));
      j["points_mm"] = std::move(points);
      j["t0"] = json_vec(d.ns.t0);
      j["margin"] = d.ns.margin;
      j["inside_full_workspace"] = d.ns.inside;
      j["wrench_N_Nmm"] = json_vec(f);
      Tensions t;
      const Status st = distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t);
      j["tension_status"] = to_string(st);
      if (st == Status::kOk) {
        j["tensions_N"] = json_vec(t.t);
        j["force_scale"] = t.scale;
        Vec17 target = Vec17::Zero();
        target.head<7>() = f;
        j["residual_unscaled"] = (d.at * t.t - target).norm();
        j["residual_scaled"] = t.residual;
        j["rendered_wrench"] = json_vec((d.at * t.t).head<7>());
        // What the hand actually feels (force and moment on handle + fingers together).
        Mat17x18 whole;
        wrench_matrix(g, d.kin, d.a_so, WrenchDefinition::kWholeHand, whole);
        j["rendered_whole_hand_wrench"] = json_vec((whole * t.t).head<7>());
      } else {
        code = kExitNotOk;
      }
    } else {
      code = kExitNotOk;
    }
  }
  if (const std::string bad = mark_non_finite(j); !bad.empty()) {
    std::cerr << "error: " << bad << "\n";
    code = kExitNonFinite;
  }
  std::cout << to_text(j) << "\n";
  return code;
}

int run_demo(const std::string& config, int steps) {
  const Geometry g = load_geometry(config);
  std::cout << "design " << g.spec().name << ": sweep along x and the roll about the handle\n";
  std::cout << std::fixed << std::setprecision(2);
  Vec7 f;
  f << 2.0, 0.0, -1.0, 0.0, 0.0, 50.0, 100.0;  // N, N*mm: a light push and a pinch
  int code = kExitOk;
  for (int i = 0; i <= steps; ++i) {
    const double u = -1.0 + 2.0 * i / steps;
    Vec7 p = centre_pose(g);
    p[0] += 80.0 * u;
    p[5] = 10.0 * kDeg * u;
    StaticsData d;
    Tensions t;
    const Status s = statics(g, p, WrenchDefinition::kWholeHand, d);
    const Status st = s == Status::kOk ? distribute(d.at, d.ns, f, g.t_min(), g.t_max(), t) : s;
    std::cout << "x=" << std::setw(7) << p[0] << " thz=" << std::setw(6) << p[5] / kDeg << " q=[";
    for (int k = 0; k < 8; ++k) std::cout << (k ? " " : "") << d.kin.q[k];
    std::cout << "] margin=" << std::setprecision(3) << d.ns.margin << std::setprecision(2);
    if (st == Status::kOk && !(t.t.allFinite() && std::isfinite(t.scale))) {
      std::cout << " tensions: error: non-finite result\n";
      code = kExitNonFinite;
    } else if (st == Status::kOk) {
      const Vec7 rendered = (d.at * t.t).head<7>();
      std::cout << " t=[" << t.t.minCoeff() << ".." << t.t.maxCoeff() << "] N scale=" << t.scale
                << " rendered=[";
      for (int k = 0; k < 7; ++k) std::cout << (k ? " " : "") << rendered[k];
      std::cout << "]\n";
    } else {
      std::cout << " tensions: " << to_string(st) << "\n";
    }
  }
  return code;
}

}  // namespace

int exit_code() {
  return g_exit_code;
}
void set_exit_code(int code) {
  g_exit_code = code;
}

void add_model_command(CLI::App& app) {
  auto args = std::make_shared<ModelArgs>();
  auto* cmd =
      app.add_subcommand("model", "IPK/statics/tensions for a pose, or DPK for lengths (JSON)");
  cmd->add_option("-c,--config", args->config, "device config (YAML)")->check(CLI::ExistingFile);
  auto* pose = cmd->add_option("-p,--pose", args->pose,
                               "pose x,y,z (mm), θx,θy,θz (deg, rotation vector), ρ (deg)");
  cmd->add_option("-w,--wrench", args->wrench, "wrench Fx,Fy,Fz (N), Mx,My,Mz (N*mm), τρ (N*mm)");
  auto* lengths =
      cmd->add_option("-q,--lengths", args->lengths, "eight cable lengths (mm): solve the DPK");
  cmd->add_option("-g,--guess", args->guess,
                  "DPK warm start pose (as --pose); cold start without it");
  cmd->add_option("--max-residual", args->max_residual_mm,
                  "DPK: a larger least-squares residual (mm) is reported \"inconsistent\"")
      ->check(common::finite_in(1e-6, 1e3))
      ->capture_default_str();
  cmd->add_option("--wrench-def", args->definition, "wrench definition: whole-hand or paper")
      ->check(CLI::IsMember({"whole-hand", "paper"}));
  pose->excludes(lengths);
  cmd->callback([args] {
    if (args->pose.empty() && args->lengths.empty())
      throw CLI::ValidationError("model", "give --pose or --lengths");
    set_exit_code(run_model(*args));
  });

  auto demo = std::make_shared<std::pair<std::string, int>>(shipped_config("default.yaml"), 8);
  auto* d = app.add_subcommand(
      "demo", "model demo: a pose sweep printing lengths, tensions and the rendered wrench");
  d->add_option("-c,--config", demo->first, "device config (YAML)")->check(CLI::ExistingFile);
  d->add_option("-n,--steps", demo->second, "sweep steps")->check(CLI::Range(1, 10000));
  d->callback([demo] { set_exit_code(run_demo(demo->first, demo->second)); });
}

}  // namespace cdhd::tool
