#pragma once
// Design optimiser: differential evolution over the 14 design parameters of docs/model.md §7.
//
// Objective (lower is better), in stages (the useful volume is 0 until the centre is inside
// the target box ±tilt (θx, θy), ±roll (θz), ρ ∈ [rho_lo, rho_hi]):
//   stage 1, centre outside the target box, one of
//     kMargin: cost = 2 + min_corner_margin − worst-corner margin at the centre (≥ 2);
//     kBox (default): cost = 3 − margin at θ = 0 while even that is outside (≥ 3), then
//       2 − κ (in (1, 2)) with κ the largest scale of the target box that the centre passes;
//       the worst-corner margin stalls at designs where one cable's t0 entry changes sign
//       across the corners and creeps to 0 from below; κ keeps improving there;
//   stage 1b (min_corner_margin > 0), every corner inside but the worst margin below the
//     required one: cost = 1 − margin / min_corner_margin (in (0, 1));
//   stage 2, worst-corner margin above min_corner_margin: cost = −useful volume / 10⁶ mm³.
// Invalid designs (the platform cannot be built, a finger cable shorter than the finger radius,
// a handle longer than the bound) cost more than any stage-1 design, graded by how far they
// are from valid so that the search is pushed back. Degenerate designs, where A^T nearly loses
// rank at the centre (aligned cables: the margin then creeps to 0 from below without ever
// crossing), are penalised by their conditioning.
//
// Configuration-time code (allocates, may throw).

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "cdhd/device/geometry.hpp"
#include "cdhd/device/workspace_model.hpp"

namespace cdhd::device {

// ---------------------------------------------------------------------------------------------
// Differential evolution (generic).

enum class DeStrategy : std::uint8_t { kBest1Bin, kRand1Bin, kCurrentToBest1Bin };

struct DeProgress {
  int restart = 0;
  int generation = 0;
  std::size_t evaluations = 0;
  double best_cost = 0.0;
  double median_cost = 0.0;
  double seconds = 0.0;
  const std::vector<double>* best = nullptr;
};

struct DeOptions {
  int population = 0;         // 0: 10 per parameter
  int generations = 200;      // per run (the first run and every restart)
  double mutation_min = 0.5;  // F drawn per generation in [min, max] (dither)
  double mutation_max = 1.0;
  double crossover = 0.9;
  DeStrategy strategy = DeStrategy::kBest1Bin;
  std::uint64_t seed = 1;
  int restarts = 0;               // fresh populations (keeping the best so far) after stagnation
  int stall_generations = 40;     // a run ends after this many generations without improvement
  double stall_tolerance = 1e-6;  // improvement smaller than this does not count
  int threads = 2;                // cost evaluations in parallel (results independent of it)
  double time_limit = 0.0;        // s, 0 = none; checked between generations
  std::function<void(const DeProgress&)> progress;  // called after every generation
};

struct DeResult {
  std::vector<double> best;
  double best_cost = std::numeric_limits<double>::infinity();
  std::size_t evaluations = 0;
  int generations = 0;  // total over all runs
  int runs = 0;         // 1 + restarts actually made
  bool stopped_by_time = false;
  double seconds = 0.0;
};

using CostFunction = std::function<double(const std::vector<double>&)>;

/// Minimises `cost` over the box [lo, hi]. `initial` vectors (clipped to the box) replace the
/// first members of the first population. Deterministic for a seed, whatever `threads`.
/// `cost` must be thread-safe. Throws ConfigError naming the bad option.
DeResult differential_evolution(const CostFunction& cost, const std::vector<double>& lo,
                                const std::vector<double>& hi, const DeOptions& opt,
                                const std::vector<std::vector<double>>& initial = {});

// ---------------------------------------------------------------------------------------------
// The device design problem.

inline constexpr int kDesignParameters = 14;
using DesignVector = std::array<double, kDesignParameters>;

/// The paper's bounds: anchors anywhere on their panels (y ∈ ±350, z ∈ ±320 mm), passive
/// lengths 30–200 mm.
struct DesignBounds {
  DesignVector lo{};
  DesignVector hi{};
  static DesignBounds paper();
};
/// Names P1..P14 with their meaning in the docs/model.md §7 reading.
const std::array<const char*, kDesignParameters>& design_parameter_names();

enum class FirstStage : std::uint8_t { kBox, kMargin };

struct DesignObjectiveOptions {
  OrientationRanges ranges{};  // the useful-workspace box, symmetric (default ±15°, ρ 20–35°)
  FirstStage first_stage = FirstStage::kBox;
  VolumeOptions volume{};  // resolution of the stage-2 volume (threads ignored: 1)
  double max_handle_length = std::numeric_limits<double>::infinity();  // bound on 2h (mm)
  double min_conditioning = 1e-4;  // below this at the centre pose, the design is penalised
  double min_corner_margin = 0.0;  // stage 2 only above this worst-corner margin (robust designs)
  WrenchDefinition wrench = WrenchDefinition::kWholeHand;
  static DesignObjectiveOptions coarse();  // the optimiser's default: 6 subdivisions, 2 mm
};

struct DesignScore {
  double cost = std::numeric_limits<double>::infinity();
  bool valid = false;                    // the geometry can be built and respects the handle bound
  std::string reason;                    // why not, when !valid
  double handle_length = 0;              // 2h (mm)
  double centre_margin = kFailedMargin;  // worst corner margin at the centre
  double box_scale = 0.0;  // κ: largest fraction of the target box passed at the centre (kBox)
  bool centre_inside = false;
  double volume = 0.0;  // useful volume (mm³), stage 2 only
  double conditioning = 0.0;
};

/// Scores one design (thread-safe).
DesignScore evaluate_design(const DesignVector& p, const DesignObjectiveOptions& opt);

struct DesignOptimiserResult {
  DesignVector best{};
  DesignScore score;
  DeResult search;
};
/// Runs differential evolution on the design problem. `initial` designs seed the population.
DesignOptimiserResult optimise_design(const DesignObjectiveOptions& objective, const DeOptions& de,
                                      const DesignBounds& bounds = DesignBounds::paper(),
                                      const std::vector<DesignVector>& initial = {});

/// The 14 parameters of a spec in the docs/model.md §7 reading (inverse of spec_from_parameters);
/// throws ConfigError naming the anchor when the spec does not follow that reading.
DesignVector parameters_from_spec(const GeometrySpec& spec);

}  // namespace cdhd::device
