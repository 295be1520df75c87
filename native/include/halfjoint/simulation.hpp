#pragma once
// The per-frame loop of MODEL.md 5 and 4: fatigue-aware prioritized IK, then static
// torques, half-joint split, strengths and the fatigue update.
//
//   Simulation::step(dt_anim, dt_sim):
//     1. up to max_iterations linearized IK steps (prioritized_ik.hpp) from the frame's
//        start pose q0; every step is bounded so that the frame's motion stays inside
//        [q_min, q_max] and inside q0 +- v_max dt_anim (MODEL.md 5: "at a rate compatible
//        with joint velocity"), both handled by the clamping loop so the speed limit keeps
//        the task priorities; stops early once every enabled task is within its tolerance
//        and the last step moved no dof by more than `tolerance`;
//     2. forward kinematics, muscle torques (MODEL.md 2), split into half-joints;
//     3. strengths st0(q) (StrengthModel, MODEL.md 3) and the fatigue step over dt_sim
//        (FatigueBank, MODEL.md 4), with the fatigue at the start of the step.
// Deterministic: the same state and inputs give the same bits. The whole evolving state
// (angles, fatigue bank with its floating-average histories, simulated time) can be saved
// and restored, so callers can cache frames and resume from any of them.
//
// Loads and supports are attached to bones and given in REST armature coordinates; they
// move with their bones as the pose changes (unlike muscle_torques() of MODEL.md 8, whose
// points are at the current pose). Forces keep their armature-space direction.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "halfjoint/fatigue.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/named_enum.hpp"
#include "halfjoint/prioritized_ik.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/state_format.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/tasks.hpp"
#include "halfjoint/torque_gradient.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

constexpr double kDefaultFatigueGuard = 0.6;  // f_guard, MODEL.md 5.2 and 6
constexpr double kDefaultGuardBeta = 0.05;    // beta
constexpr double kDefaultComfortK = 4.0;      // k of the comfort cost, MODEL.md 5.4
constexpr double kDefaultMaxJointSpeed = 3.14159265358979323846;  // 180 deg/s, rad/s

enum class GuardActivation { Inequality, Raise };
inline constexpr EnumName<GuardActivation> kGuardActivationNames[] = {
    {"inequality", GuardActivation::Inequality,
     "a guard row whenever the step violates the guard inequality (also in a held pose)"},
    {"raise", GuardActivation::Raise,
     "a guard row only when the step would raise the torque (MODEL.md 5.2 literally)"},
};
// Error naming "guard_activation" for an unknown name.
GuardActivation parse_guard_activation(const std::string& name);
std::string to_string(GuardActivation activation);

// Ranges of the options (limits.hpp): validate() checks them and halfjoint.options() lists
// them, so the two cannot disagree.
inline constexpr Range kFatigueGuardRange = closed_open(0.0, 1.0);  // f_guard
inline constexpr Range kNonNegative = at_least(0.0);                // beta, comfort_k, damping
inline constexpr Range kPositive = above(0.0);                      // speeds, tolerances, steps
inline constexpr Range kComfortGainRange = open_closed(0.0, 1.0);   // comfort_gain
inline constexpr Range kIterationRange = at_least(0.0);             // max_iterations

struct SimulationOptions {
  FatigueParams fatigue;                  // MODEL.md 4 (factors, integrator, windows, curve, model)
  double f_guard = kDefaultFatigueGuard;  // in [0, 1)
  double beta = kDefaultGuardBeta;        // >= 0
  double comfort_k = kDefaultComfortK;    // >= 0
  double v_max = kDefaultMaxJointSpeed;   // rad per second of animation time, > 0
  bool guards = true;                     // MODEL.md 5.2 switch
  // When a guard row is created. Inequality (default): the guard is the inequality
  // d tau_h/dq . dq <= rhs and its row is added when a step violates it, so a tired
  // half-joint is relieved also while the pose holds still (a static hold moves no dof,
  // and "the step would raise the torque" would never fire). Raise: MODEL.md 5.2 read
  // literally, the row is added only when the step would raise tau_h (d tau_h . dq > 0).
  // Either way a dof whose muscle torque is at the rounding level (<= 1e-12 x the largest)
  // loads neither half-joint and gets no guard row (its sign is round-off).
  GuardActivation guard_activation = GuardActivation::Inequality;
  bool comfort = true;      // MODEL.md 5.4 switch
  int max_iterations = 10;  // IK steps per frame, >= 0
  double tolerance = 1e-4;  // rad: "no dof moves more" for early convergence
  PrioritizedIkOptions ik;  // damping lambda, rank tolerance, comfort step
  // The error of one task fed to one IK step is clamped to these norms (metres for
  // position and centre of mass, radians for orientation) so that far targets are
  // approached along straight lines instead of through the linearization's overshoot.
  double max_position_error = 0.2;
  double max_orientation_error = 0.5;
  // Largest change of any dof in one IK step (rad); a longer step is scaled down as a
  // whole, which keeps the priorities (every level's J dq scales alike). Near singular
  // poses the damped inverse can amplify errors by up to 1 / (2 lambda).
  double max_step = 0.05;
  // Where the two-foot split point t comes from (MODEL.md 2; static_torques.hpp). It
  // overrides the split of the LoadCase given to set_loads.
  SupportSplit support_split = SupportSplit::Resultant;

  // Throws Error naming the field.
  void validate() const;
};

// Everything one frame reports (MODEL.md 4.8 per half-joint, plus the IK).
struct SimulationFrame {
  Eigen::VectorXd angles;         // n_dofs, after the step
  Eigen::VectorXd muscle_torque;  // n_dofs, tau_m
  // 2 n_dofs each: the values the fatigue step used (fatigue: after the step).
  Eigen::VectorXd torque, st0, strength, normalized_torque, mht, fatigue_factor, recovery_factor,
      mean_normalized_torque, window, mdr, fatigue;
  Eigen::Array<bool, Eigen::Dynamic, 1> overloaded, exhausted;
  // Half-joints no muscle group drives (StrengthModel::passive): their torque is reported,
  // their fatigue is fed no load, they get no guard and no comfort weight.
  Eigen::Array<bool, Eigen::Dynamic, 1> passive;
  Eigen::VectorXd task_errors;  // per task id: |e| at the final pose (0 when disabled)
  // Per dof at the final pose (MODEL.md 1): the joint centre o_d and the unit axis its
  // torque is about (a_d, or its bone's torque frame, MODEL.md 1.1), armature space: what a
  // viewer needs to draw the half-joints without a second pass of forward kinematics.
  std::vector<Vec3> dof_origins, dof_axes;
  // Per bone at the final pose: head and tail, armature space (the solved skeleton).
  std::vector<Vec3> bone_heads, bone_tails;
  int iterations = 0;  // IK steps done
  bool converged = false;
  double time = 0.0;               // simulated seconds after the step
  std::vector<int> active_guards;  // half-joints with an active guard row (last IK step)
  // Two supports (MODEL.md 2): the split point t used (clamped to [0, 1]), where the
  // floor point really projects (t_unclamped), and tipping = t_unclamped outside [0, 1]
  // (the pose would tip over; the torques are those of the clamped t). NaN, NaN, false
  // with fewer than two supports.
  double support_t = std::numeric_limits<double>::quiet_NaN();
  double support_t_unclamped = std::numeric_limits<double>::quiet_NaN();
  bool tipping = false;
};

// The evolving state; a plain value. `fingerprint` says what it was saved with
// (state_format.hpp): restore_state refuses a state of another simulation.
struct SimulationState {
  Eigen::VectorXd angles;
  double time = 0.0;
  std::int64_t frame = 0;
  FatigueBank::State fatigue;
  StateFingerprint fingerprint;
};

class Simulation {
 public:
  // strength: nullopt = generic assumed strengths (StrengthModel(model) with every
  // half-joint generic). The skeleton and strength model are copied. Error when the
  // skeleton has more than kMaxSimulationDofs dofs (limits.hpp).
  //
  // A skeleton with no dofs (no bones, or every axis locked) is valid: it has no
  // half-joints, so nothing can fatigue and there is nothing for the IK to move. step()
  // is then a valid empty frame (every array of size 0, converged, no iterations) that
  // advances time and the frame count, and evaluate() returns the same empty frame. Why
  // not an Error: "nothing is computed" is the correct physical answer for a rigid body,
  // and callers (the add-on's Live mode, a bake) keep working frame after frame and can
  // say why nothing is shown, instead of failing or special-casing the rig.
  Simulation(const Skeleton& model, std::optional<StrengthModel> strength = std::nullopt,
             const SimulationOptions& options = {});

  const Skeleton& skeleton() const { return model_; }
  const SimulationOptions& options() const { return options_; }
  const StrengthModel& strength() const { return strength_; }
  int dof_count() const { return model_.dof_count(); }
  int half_joint_count() const { return model_.half_joint_count(); }

  // ---- tasks (ids are 0, 1, ... in the order added) ----
  // Validates (Error naming "task <id>"), including the level it joins: a level may not
  // hold more rows than the skeleton has dofs. Returns the id.
  int add_task(const Task& task);
  int task_count() const { return static_cast<int>(tasks_.size()); }
  const Task& task(int id) const;
  // Position task: target point; orientation: rotation; CoM: (x, y).
  void set_position_target(int id, const Vec3& target);
  void set_orientation_target(int id, const Mat3& target);
  void set_com_target(int id, const std::optional<Eigen::Vector2d>& target);  // nullopt: supports
  void set_task_enabled(int id, bool enabled);
  // Current value of what the task controls (point, or CoM x, y in the first two entries).
  Vec3 task_position(int id);
  Mat3 task_rotation(int id);

  // ---- loads (rest armature coordinates, attached to bones) ----
  void set_loads(const LoadCase& rest_loads);  // validated
  const LoadCase& loads() const { return rest_loads_; }

  // ---- state ----
  void set_angles(const Eigen::VectorXd& q);  // n_dofs, finite
  const Eigen::VectorXd& angles() const { return q_; }
  void set_fatigue(const Eigen::VectorXd& f);  // 2 n_dofs values in [0, 1]
  const std::vector<double>& fatigue() const { return bank_.fatigue(); }
  // Per-half-joint fatigue model (MODEL.md 7: endurance curve per region, three-compartment
  // F, R, r per joint and direction). All half-joints start with options().fatigue.
  const FatigueParams& half_joint_fatigue(int h) const;
  // Validates (Error naming "half_joint_fatigue[h]"), then rebuilds the fatigue bank:
  // every fatigue level is kept (three-compartment pools at rest with MF = f), the
  // floating-average histories restart empty. Meant for rig setup; a state saved before
  // the change may no longer fit (restore_state throws).
  void set_half_joint_fatigue(int h, const FatigueParams& params);
  double time() const { return time_; }
  // What saved states of this simulation carry (changes with set_half_joint_fatigue).
  const StateFingerprint& fingerprint() const { return fingerprint_; }
  SimulationState save_state() const;
  // Error, with nothing changed, when the state comes from a simulation with another
  // skeleton, strength model, fatigue model or options (its fingerprint), when its shapes
  // differ, or when a value is out of range: angles and histories not finite, time outside
  // [0, kMaxSimulatedSeconds], frame < 0, fatigue or three-compartment pools outside
  // [0, 1] (as set_fatigue), history cursors inconsistent with their grid.
  void restore_state(const SimulationState& state);
  // The byte image of save_state() with its checksum (state_format.hpp; for Python and
  // caches). deserialize_state also refuses a corrupted or truncated image.
  std::string serialize_state() const;
  void deserialize_state(const std::string& bytes);
  // The same without intermediate copies (the Python bindings write the image straight
  // into a bytes object and read it in place): serialized_state_size() bytes into `out`;
  // the image is decoded into storage the simulation keeps for the next restore.
  std::size_t serialized_state_size() const;
  void serialize_state(char* out) const;
  void deserialize_state(const char* data, std::size_t size);

  // One frame (see the file comment). dt_anim, dt_sim > 0 and finite, else Error.
  const SimulationFrame& step(double dt_anim, double dt_sim);
  // The outputs at the current pose and fatigue without any IK step or state change
  // (FatigueBank::evaluate: fatigue = the current level).
  const SimulationFrame& evaluate();
  const SimulationFrame& last_frame() const { return frame_; }

  // The last IK iteration's problem as the solver holds it (levels, guard candidates,
  // comfort) and the bounds of its step, for inspection and tests (tests/native's dense
  // reference of MODEL.md 5). Valid until the next step().
  const PrioritizedIk& last_ik_problem() const { return ik_; }
  const Eigen::VectorXd& last_ik_lower() const { return lower_; }
  const Eigen::VectorXd& last_ik_upper() const { return upper_; }

 private:
  // frame_.torque without the passive half-joints' share: what the muscles hold.
  const double* muscle_held_torque();
  void check_task_id(int id) const;
  void check_level_rows(int priority, int extra_rows, int skip_id) const;
  void rebuild_levels();
  // FK, CoM and the current-pose load case at q.
  void evaluate_pose(const Eigen::VectorXd& q);
  // The passes of ik_iteration: the task levels (returns whether all tasks are met), and
  // the fatigue guard candidates and comfort term at the current pose.
  bool add_task_levels();
  void add_guards_and_comfort(bool first);
  // One IK step from q_ (bounds lower/upper on the step); returns max |dq|.
  double ik_iteration(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, bool first,
                      bool* tasks_met);
  // Torques, split, strengths into frame_ and the torque inputs at the current pose.
  void evaluate_outputs();
  FatigueOutputs fatigue_outputs();

  Skeleton model_;
  StrengthModel strength_;
  SimulationOptions options_;
  std::vector<Task> tasks_;
  LoadCase rest_loads_;
  LoadCase current_loads_;
  Eigen::VectorXd q_;
  double time_ = 0.0;
  std::int64_t frame_index_ = 0;
  FatigueBank bank_;
  StateFingerprint fingerprint_;
  SimulationState restore_scratch_;  // deserialize_state decodes here (no allocation)
  SimulationFrame frame_;

  // Working storage, reused every frame.
  Workspace ws_;
  PrioritizedIk ik_;
  PrioritizedIkReport report_;
  TorqueGradientScratch gradient_scratch_;
  Eigen::MatrixXd dtau_;  // n x n
  Eigen::VectorXd tau_m_, tau_h_, tau_h_start_, st0_, st_, comfort_gradient_, weights_;
  Eigen::VectorXd dq_, lower_, upper_, q_start_;
  Eigen::VectorXd task_error_;
  Eigen::MatrixXd task_jacobian_, scratch3_;
  std::vector<int> level_priorities_;          // distinct priorities, ascending
  std::vector<std::vector<int>> level_tasks_;  // task ids per level, in id order
  std::vector<int> guard_half_joint_;          // candidate -> half-joint
  std::vector<double> fatigue_scratch_;
  Eigen::VectorXd fatigue_torque_;  // frame_.torque with passive half-joints at 0
};

}  // namespace halfjoint
