#pragma once
// Three-compartment controller model of muscle fatigue (Xia & Frey-Law 2008) with the
// rest recovery factor r of the 3CC-r model (Looft, Herkert & Frey-Law 2018): the
// alternative fatigue model of MODEL.md section 7. Data: shared/data/endurance.md.
//
// Compartments are fractions of the motor-unit pool: active MA, fatigued MF, resting MR,
// MA + MF + MR = 1. The target load TL is the half-joint's normalized torque T.
#include <string>
#include <vector>

namespace halfjoint {

struct ThreeCompartmentParams {
  double F = 0.00970;         // fatigue rate, 1/s (Frey-Law et al. 2012, "general")
  double R = 0.00091;         // recovery rate, 1/s
  double r = 15.0;            // rest recovery multiplier (Looft et al. 2018): R -> r R when TL = 0
  double LD = 10.0;           // controller development gain, 1/s (open implementations)
  double LR = 10.0;           // controller relaxation gain, 1/s
  double max_substep = 0.01;  // s; explicit substeps keep LD * h <= 0.1 (stable, monotone)

  // Throws Error naming the field when a value is not finite and positive (r >= 1 is not
  // required: r = 1 gives the original 3CC model), or max_substep outside [1e-4, 0.02] s.
  void validate() const;
};

struct ThreeCompartmentState {
  double MA = 0.0;  // active
  double MF = 0.0;  // fatigued
  double MR = 1.0;  // resting
};

// Named parameter sets. Frey-Law, Looft & Heitsman 2012 (Table 1) with r = 15 (Looft 2018):
// "general", "ankle", "trunk", "elbow", "grip" (alias "hand"), "knee", "shoulder".
// Rakshit, Xiang & Yang 2021 per-direction 3CC-r fits: "rakshit_ankle", "rakshit_elbow",
// "rakshit_hand", "rakshit_knee", "rakshit_elbow_flexor_male" (direction-specific rows map
// onto half-joints: give the flexor half-joint the flexor row). Unknown names throw Error.
ThreeCompartmentParams three_compartment_params(const std::string& name);
std::vector<std::string> three_compartment_param_names();

// Controller C of Xia & Frey-Law 2008 (endurance.md): drives MA towards TL, limited by the
// resting pool MR.
double three_compartment_controller(const ThreeCompartmentState& s, double TL,
                                    const ThreeCompartmentParams& p);

// Advances the state by dt seconds at constant target load TL >= 0, in explicit substeps of
// at most p.max_substep (any dt > 0 is stable). During rest (TL == 0) the recovery rate is
// r R (3CC-r). Error when that needs more than 1e7 substeps (or dt is negative or NaN).
void advance_three_compartment(ThreeCompartmentState& s, double TL, double dt,
                               const ThreeCompartmentParams& p);

// Task failure: the active and resting pools together cannot meet the target, MA + MR < TL.
bool three_compartment_task_failure(const ThreeCompartmentState& s, double TL);

// Fatigue level of a half-joint under the 3CC model, in [0, 1]:
//   f = MF / (1 - TL), clamped to [0, 1]; f = 1 at task failure.
// Why: MA + MR < TL is the same as MF > 1 - TL, so f reaches 1 exactly at task failure and
// the paper's "exhausted" flag (f >= 1) keeps its meaning; at rest (TL = 0) f = MF, the
// fatigued share of the pool, which recovers at r R.
double three_compartment_fatigue_level(const ThreeCompartmentState& s, double TL);

// Sets the state for an initial fatigue level f at rest: MF = f, MR = 1 - f, MA = 0.
ThreeCompartmentState three_compartment_state_at_rest(double fatigue);

// Closed-form endurance time of a sustained hold at TL (endurance.md):
// ET = -ln(1 - R(1 - TL)/(F TL)) / R seconds; +inf when the hold never fails.
double three_compartment_endurance_time(double TL, const ThreeCompartmentParams& p);

}  // namespace halfjoint
