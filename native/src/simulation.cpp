#include "halfjoint/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint {
namespace {

void require_positive(double v, const char* what) { require_range(v, kPositive, what); }

// Muscle torques at or below this x the largest are rounding noise (ik_iteration).
constexpr double kTorqueNoise = 1e-12;

std::vector<FatigueParams> params_of(const FatigueBank& bank) {
  std::vector<FatigueParams> all;
  all.reserve(bank.size());
  for (std::size_t i = 0; i < bank.size(); ++i) all.push_back(bank.params(i));
  return all;
}

// Largest |v_i|, 0 for an empty vector (a skeleton without dofs): Eigen's maxCoeff() of
// an empty vector is undefined.
double max_abs(const Eigen::VectorXd& v) { return v.size() > 0 ? v.cwiseAbs().maxCoeff() : 0.0; }

// Scales e so that |e| <= limit (MODEL.md 5: the linearized step is only trusted nearby).
void clamp_norm(Eigen::Ref<Eigen::VectorXd> e, double limit) {
  const double n = e.norm();
  if (n > limit) e *= limit / n;
}

}  // namespace

GuardActivation parse_guard_activation(const std::string& name) {
  return parse_enum(kGuardActivationNames, name, "guard_activation", "value");
}
std::string to_string(GuardActivation activation) {
  return enum_name(kGuardActivationNames, activation);
}

void SimulationOptions::validate() const {
  fatigue.validate();
  require_range(f_guard, kFatigueGuardRange, "f_guard");
  require_range(beta, kNonNegative, "beta");
  require_range(comfort_k, kNonNegative, "comfort_k");
  require_range(v_max, kPositive, "v_max");
  require_range(max_iterations, kIterationRange, "max_iterations");
  require_range(tolerance, kPositive, "tolerance");
  require_range(ik.damping, kNonNegative, "damping");
  require_range(ik.rank_tolerance, kPositive, "rank_tolerance");
  require_range(ik.comfort_gain, kComfortGainRange, "comfort_gain");
  require_range(ik.comfort_max_step, kPositive, "comfort_max_step");
  require_range(max_position_error, kPositive, "max_position_error");
  require_range(max_orientation_error, kPositive, "max_orientation_error");
  require_range(max_step, kPositive, "max_step");
}

Simulation::Simulation(const Skeleton& model, std::optional<StrengthModel> strength,
                       const SimulationOptions& options)
    : model_(model),
      strength_(strength ? std::move(*strength) : StrengthModel(model)),
      options_(options) {
  options_.validate();
  require_size(static_cast<std::size_t>(model_.dof_count()), kMaxSimulationDofs,
               "Simulation: the skeleton's dof count");
  if (strength_.half_joint_count() != model_.half_joint_count()) {
    throw Error("strength: the strength model has " + std::to_string(strength_.half_joint_count()) +
                " half-joints, the skeleton " + std::to_string(model_.half_joint_count()));
  }
  const int n = model_.dof_count(), nh = model_.half_joint_count();
  bank_ = FatigueBank(static_cast<std::size_t>(nh), options_.fatigue);
  q_.setZero(n);
  ws_.resize(model_);
  ik_.resize(n);
  gradient_scratch_.resize(model_);
  dtau_.setZero(n, n);
  tau_m_.setZero(n);
  tau_h_.setZero(nh);
  tau_h_start_.setZero(nh);
  st0_.setZero(nh);
  st_.setZero(nh);
  comfort_gradient_.setZero(n);
  weights_.setZero(n);
  dq_.setZero(n);
  lower_.setZero(n);
  upper_.setZero(n);
  q_start_.setZero(n);
  scratch3_.setZero(3, n);
  fatigue_scratch_.assign(nh, 0.0);
  SimulationFrame& f = frame_;
  f.angles.setZero(n);
  f.muscle_torque.setZero(n);
  for (Eigen::VectorXd* v :
       {&f.torque, &f.st0, &f.strength, &f.normalized_torque, &f.mht, &f.fatigue_factor,
        &f.recovery_factor, &f.mean_normalized_torque, &f.window, &f.mdr, &f.fatigue}) {
    v->setZero(nh);
  }
  f.overloaded.setConstant(nh, false);
  f.exhausted.setConstant(nh, false);
  current_loads_.split = rest_loads_.split = options_.support_split;
  f.passive.setConstant(nh, false);
  for (int h = 0; h < nh; ++h) f.passive[h] = strength_.passive(h);
  fatigue_torque_.setZero(nh);
  fingerprint_ = {hash_skeleton(model_), hash_strength(strength_), hash_fatigue(params_of(bank_)),
                  hash_options(options_)};
}

const double* Simulation::muscle_held_torque() {
  if (!frame_.passive.any()) return frame_.torque.data();
  fatigue_torque_ = (frame_.passive).select(0.0, frame_.torque);
  return fatigue_torque_.data();
}

// ---------------------------------------------------------------------------------------
// Tasks

void Simulation::check_task_id(int id) const {
  if (id < 0 || id >= task_count()) {
    throw Error("task id " + std::to_string(id) + " out of range (" + std::to_string(task_count()) +
                " tasks)");
  }
}

const Task& Simulation::task(int id) const {
  check_task_id(id);
  return tasks_[id];
}

void Simulation::check_level_rows(int priority, int extra_rows, int skip_id) const {
  int rows = extra_rows;
  for (int i = 0; i < task_count(); ++i) {
    if (i != skip_id && tasks_[i].enabled && tasks_[i].priority == priority) {
      rows += tasks_[i].rows();
    }
  }
  if (rows > model_.dof_count()) {
    throw Error("priority level " + std::to_string(priority) + " would have " +
                std::to_string(rows) + " rows, more than the " +
                std::to_string(model_.dof_count()) + " dofs");
  }
}

int Simulation::add_task(const Task& task) {
  const int id = task_count();
  const std::string who = "task " + std::to_string(id);
  validate_task(model_, task, who);
  if (task.enabled) check_level_rows(task.priority, task.rows(), -1);
  tasks_.push_back(task);
  rebuild_levels();
  return id;
}

void Simulation::rebuild_levels() {
  level_priorities_.clear();
  for (const Task& t : tasks_) {
    if (t.enabled) level_priorities_.push_back(t.priority);
  }
  std::sort(level_priorities_.begin(), level_priorities_.end());
  level_priorities_.erase(std::unique(level_priorities_.begin(), level_priorities_.end()),
                          level_priorities_.end());
  level_tasks_.assign(level_priorities_.size(), {});
  for (size_t l = 0; l < level_priorities_.size(); ++l) {
    for (int i = 0; i < task_count(); ++i) {
      if (tasks_[i].enabled && tasks_[i].priority == level_priorities_[l]) {
        level_tasks_[l].push_back(i);
      }
    }
  }
  task_error_.setZero(3);
  task_jacobian_.setZero(3, model_.dof_count());
  frame_.task_errors.setZero(task_count());
}

void Simulation::set_position_target(int id, const Vec3& target) {
  check_task_id(id);
  Task t = tasks_[id];
  if (t.kind != TaskKind::Position) {
    throw Error("task " + std::to_string(id) + ": not a position task");
  }
  t.target_position = target;
  validate_task(model_, t, "task " + std::to_string(id));
  tasks_[id] = t;
}

void Simulation::set_orientation_target(int id, const Mat3& target) {
  check_task_id(id);
  Task t = tasks_[id];
  if (t.kind != TaskKind::Orientation) {
    throw Error("task " + std::to_string(id) + ": not an orientation task");
  }
  t.target_rotation = target;
  validate_task(model_, t, "task " + std::to_string(id));
  tasks_[id] = t;
}

void Simulation::set_com_target(int id, const std::optional<Eigen::Vector2d>& target) {
  check_task_id(id);
  Task t = tasks_[id];
  if (t.kind != TaskKind::CenterOfMass) {
    throw Error("task " + std::to_string(id) + ": not a centre-of-mass task");
  }
  t.target_support_centre = !target.has_value();
  if (target) t.target_com = *target;
  validate_task(model_, t, "task " + std::to_string(id));
  tasks_[id] = t;
}

void Simulation::set_task_enabled(int id, bool enabled) {
  check_task_id(id);
  if (enabled && !tasks_[id].enabled) check_level_rows(tasks_[id].priority, tasks_[id].rows(), id);
  tasks_[id].enabled = enabled;
  rebuild_levels();
}

Vec3 Simulation::task_position(int id) {
  check_task_id(id);
  evaluate_pose(q_);
  const Task& t = tasks_[id];
  switch (t.kind) {
    case TaskKind::Position:
      return transform_point(ws_, t.bone, t.point);
    case TaskKind::CenterOfMass:
      return ws_.center_of_mass;
    case TaskKind::Orientation:
      return ws_.head[t.bone];
  }
  return Vec3::Zero();
}

Mat3 Simulation::task_rotation(int id) {
  check_task_id(id);
  if (tasks_[id].kind != TaskKind::Orientation) return Mat3::Identity();
  evaluate_pose(q_);
  return ws_.rotation[tasks_[id].bone];
}

// ---------------------------------------------------------------------------------------
// Loads and state

void Simulation::set_loads(const LoadCase& rest_loads) {
  validate(model_, rest_loads);
  rest_loads_ = rest_loads;
  rest_loads_.split = options_.support_split;  // the option decides (simulation.hpp)
  current_loads_ = rest_loads_;
}

void Simulation::set_angles(const Eigen::VectorXd& q) {
  if (q.size() != model_.dof_count()) {
    throw Error("angles: expected " + std::to_string(model_.dof_count()) + " values, got " +
                std::to_string(q.size()));
  }
  for (Eigen::Index d = 0; d < q.size(); ++d) {
    require_finite(q[d], "angles[" + std::to_string(d) + "]");
  }
  q_ = q;
}

void Simulation::set_fatigue(const Eigen::VectorXd& f) {
  const int nh = half_joint_count();
  if (f.size() != nh) {
    throw Error("fatigue: expected " + std::to_string(nh) + " values, got " +
                std::to_string(f.size()));
  }
  for (int h = 0; h < nh; ++h) {
    if (!(std::isfinite(f[h]) && f[h] >= 0.0 && f[h] <= 1.0)) {
      throw Error("fatigue[" + std::to_string(h) + "] must be in [0, 1], got " +
                  std::to_string(f[h]));
    }
  }
  bank_.set_fatigue(std::vector<double>(f.data(), f.data() + nh));
}

const FatigueParams& Simulation::half_joint_fatigue(int h) const {
  if (h < 0 || h >= half_joint_count()) {
    throw Error("half-joint " + std::to_string(h) + " out of range (" +
                std::to_string(half_joint_count()) + " half-joints)");
  }
  return bank_.params(static_cast<size_t>(h));
}

void Simulation::set_half_joint_fatigue(int h, const FatigueParams& params) {
  half_joint_fatigue(h);  // range check
  try {
    params.validate();
  } catch (const Error& e) {
    throw Error("half_joint_fatigue[" + std::to_string(h) + "]: " + e.what());
  }
  const int nh = half_joint_count();
  std::vector<FatigueParams> all;
  all.reserve(nh);
  for (int i = 0; i < nh; ++i) all.push_back(bank_.params(static_cast<size_t>(i)));
  all[h] = params;
  const std::vector<double> f = bank_.fatigue();
  FatigueBank bank(std::move(all));
  bank.set_fatigue(f);
  bank_ = std::move(bank);
  fingerprint_.fatigue = hash_fatigue(params_of(bank_));
}

SimulationState Simulation::save_state() const {
  return SimulationState{q_, time_, frame_index_, bank_.save(), fingerprint_};
}

void Simulation::restore_state(const SimulationState& state) {
  // Everything is checked before anything changes: a refused state leaves the simulation
  // as it was.
  check_fingerprint(state.fingerprint, fingerprint_);
  if (state.angles.size() != model_.dof_count()) {
    throw Error("restore_state: the state has " + std::to_string(state.angles.size()) +
                " angles, the skeleton " + std::to_string(model_.dof_count()) + " dofs");
  }
  for (Eigen::Index d = 0; d < state.angles.size(); ++d) {
    require_finite(state.angles[d], "restore_state: angles[" + std::to_string(d) + "]");
  }
  require_range(state.time, 0.0, kMaxSimulatedSeconds, "restore_state: time");
  if (state.frame < 0) {
    throw Error("restore_state: frame must be >= 0, got " + std::to_string(state.frame));
  }
  try {
    bank_.restore(state.fatigue);
  } catch (const Error& e) {
    throw Error(std::string("restore_state: ") + e.what());
  }
  q_ = state.angles;
  time_ = state.time;
  frame_index_ = state.frame;
}

std::string Simulation::serialize_state() const {
  // Straight from the live state: no intermediate SimulationState copy.
  return encode_state(q_, time_, frame_index_, bank_.state(), fingerprint_);
}

void Simulation::deserialize_state(const std::string& bytes) {
  deserialize_state(bytes.data(), bytes.size());
}

std::size_t Simulation::serialized_state_size() const {
  return encoded_state_size(q_, bank_.state());
}

void Simulation::serialize_state(char* out) const {
  encode_state(out, q_, time_, frame_index_, bank_.state(), fingerprint_);
}

void Simulation::deserialize_state(const char* data, std::size_t size) {
  decode_state(data, size, restore_scratch_);
  restore_state(restore_scratch_);
}

// ---------------------------------------------------------------------------------------
// The frame

void Simulation::evaluate_pose(const Eigen::VectorXd& q) {
  forward_kinematics(model_, q, ws_);
  center_of_mass(model_, ws_);
  // Rest-space loads carried to the current pose (sizes already match: no allocation).
  current_loads_.gravity = rest_loads_.gravity;
  for (size_t k = 0; k < rest_loads_.loads.size(); ++k) {
    const PointLoad& l = rest_loads_.loads[k];
    current_loads_.loads[k].point = transform_point(ws_, l.bone, l.point);
  }
  for (size_t k = 0; k < rest_loads_.supports.size(); ++k) {
    const Support& s = rest_loads_.supports[k];
    current_loads_.supports[k].point = transform_point(ws_, s.bone, s.point);
  }
}

// Pass 1 of an IK iteration: the task levels (MODEL.md 5.1), each task's error (clamped to
// the trusted step length) and Jacobian scaled by sqrt(weight). Returns whether every task
// is within its tolerance.
bool Simulation::add_task_levels() {
  bool met = true;
  const FloorFrame floor = floor_frame(current_loads_.gravity);  // the CoM tasks' plane
  for (size_t l = 0; l < level_tasks_.size(); ++l) {
    int rows = 0;
    for (int id : level_tasks_[l]) rows += tasks_[id].rows();
    const int level = ik_.add_level(rows);
    auto J = ik_.jacobian(level);
    auto e = ik_.error(level);
    int r = 0;
    for (int id : level_tasks_[l]) {
      const Task& t = tasks_[id];
      if (t.kind == TaskKind::CenterOfMass && t.target_support_centre &&
          current_loads_.supports.empty()) {
        throw Error("task " + std::to_string(id) +
                    ": centre-of-mass task without a target needs supports (set_loads)");
      }
      const int m = t.rows();
      evaluate_task(model_, ws_, t, current_loads_.supports, floor, task_error_.head(m),
                    task_jacobian_.topRows(m), scratch3_);
      if (task_error_.head(m).norm() > t.tolerance) met = false;
      clamp_norm(task_error_.head(m), t.kind == TaskKind::Orientation
                                          ? options_.max_orientation_error
                                          : options_.max_position_error);
      const double w = std::sqrt(t.weight);
      e.segment(r, m) = w * task_error_.head(m);
      J.middleRows(r, m) = w * task_jacobian_.topRows(m);
      r += m;
    }
  }
  return met;
}

// Pass 2: the muscle torques and their gradient at the current pose, then per dof the
// fatigue guard candidate of its loaded half-joint (MODEL.md 5.2) and its share of the
// comfort term (MODEL.md 5.4).
void Simulation::add_guards_and_comfort(bool first) {
  const int n = model_.dof_count();
  muscle_torque_gradient(model_, ws_, current_loads_, dtau_, gradient_scratch_, &tau_m_);
  const std::vector<double>& f = bank_.fatigue();
  // Strength held constant over the step (not differentiated): MODEL.md 5.4.
  strength_.evaluate(model_, ws_, f.data(), st0_.data(), st_.data(), nullptr);
  split_half_joints(tau_m_, tau_h_);
  if (first) tau_h_start_ = tau_h_;
  // A muscle torque at the rounding level of the torque sums (e.g. a dof whose axis is
  // parallel to every force it carries) loads neither half-joint: its sign is round-off,
  // so it must not decide whether a guard row exists.
  const double tau_noise = kTorqueNoise * max_abs(tau_m_);
  for (int d = 0; d < n; ++d) {
    const int h = half_joint_of(d, tau_m_[d] >= 0.0);
    const double tau_h = std::abs(tau_m_[d]);
    const double sign = tau_m_[d] >= 0.0 ? 1.0 : -1.0;
    if (frame_.passive[h]) {
      // No muscle holds it: no guard, no comfort weight (its torque still counts in
      // every muscle's through the statics).
      comfort_gradient_[d] = 0.0;
      weights_[d] = 0.0;
      continue;
    }
    // MODEL.md 5.2: row d tau_h/dq . dq = -beta ((f_h - f_guard)/(1 - f_guard)) tau_h.
    // That is the first IK step of the frame; later steps aim at the same per-frame
    // target (1 - beta x) tau_h(q_start), Newton-corrected from the current pose, so the
    // relief is beta x per frame however many iterations the frame takes.
    if (options_.guards && tau_h > tau_noise && f[h] >= options_.f_guard) {
      const double excess = (f[h] - options_.f_guard) / (1.0 - options_.f_guard);
      const double rhs = (1.0 - options_.beta * excess) * tau_h_start_[h] - tau_h;
      const double activation =
          options_.guard_activation == GuardActivation::Inequality ? rhs : 0.0;
      ik_.add_guard_candidate(sign * dtau_.row(d), rhs, activation);
      guard_half_joint_.push_back(h);
    }
    // MODEL.md 5.4: C = sum_h (1 + k f_h)(tau_h / st_h)^2; the loaded half-joint of each
    // dof carries tau_h = |tau_m[d]|, so grad C = sum_d 2 (1 + k f_h) tau_m[d] / st_h^2
    // grad tau_m[d], and the Gauss-Newton rows are sqrt(1 + k f_h) / st_h grad tau_m[d].
    const double c = 1.0 + options_.comfort_k * f[h];
    comfort_gradient_[d] = 2.0 * c * tau_m_[d] / (st_[h] * st_[h]);
    weights_[d] = std::sqrt(c) / st_[h];
  }
  if (options_.comfort) {
    // grad C = dtau^T c (into dq_ as scratch), R = diag(weights) dtau (not formed).
    dq_.noalias() = dtau_.transpose() * comfort_gradient_;
    ik_.set_comfort(dq_, weights_, dtau_);
  }
}

// One IK iteration: tasks, guards and comfort at the pose q_, the prioritized solve within
// the step bounds, then the step itself (capped at max_step).
double Simulation::ik_iteration(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                bool first, bool* tasks_met) {
  evaluate_pose(q_);
  ik_.clear();
  *tasks_met = add_task_levels();
  guard_half_joint_.clear();
  if (options_.guards || options_.comfort) add_guards_and_comfort(first);
  ik_.solve(lower, upper, options_.ik, dq_, &report_);
  const double biggest = max_abs(dq_);
  if (biggest > options_.max_step) dq_ *= options_.max_step / biggest;
  q_ += dq_;
  return max_abs(dq_);
}

FatigueOutputs Simulation::fatigue_outputs() {
  SimulationFrame& f = frame_;
  FatigueOutputs out;
  out.strength = f.strength.data();
  out.normalized_torque = f.normalized_torque.data();
  out.mht = f.mht.data();
  out.fatigue_factor = f.fatigue_factor.data();
  out.recovery_factor = f.recovery_factor.data();
  out.mean_normalized_torque = f.mean_normalized_torque.data();
  out.window = f.window.data();
  out.mdr = f.mdr.data();
  out.fatigue = f.fatigue.data();
  out.overloaded = f.overloaded.data();
  out.exhausted = f.exhausted.data();
  return out;
}

void Simulation::evaluate_outputs() {
  evaluate_pose(q_);
  muscle_torques(model_, ws_, current_loads_, frame_.muscle_torque);
  const SupportShares split = split_supports(model_, ws_, current_loads_);
  frame_.support_t = split.t;
  frame_.support_t_unclamped = split.t_unclamped;
  frame_.tipping = split.tipping;
  split_half_joints(frame_.muscle_torque, frame_.torque);
  strength_.evaluate(model_, ws_, nullptr, frame_.st0.data(), nullptr, nullptr);
  frame_.angles = q_;
  frame_.dof_origins = ws_.origin;
  frame_.dof_axes = ws_.torque_axis;
  frame_.bone_heads = ws_.head;
  frame_.bone_tails = ws_.tail;
  for (int id = 0; id < task_count(); ++id) {
    const Task& t = tasks_[id];
    const bool unset = t.kind == TaskKind::CenterOfMass && t.target_support_centre &&
                       current_loads_.supports.empty();
    frame_.task_errors[id] = t.enabled && !unset
                                 ? task_error_norm(model_, ws_, t, current_loads_.supports,
                                                   floor_frame(current_loads_.gravity))
                                 : 0.0;
  }
}

const SimulationFrame& Simulation::step(double dt_anim, double dt_sim) {
  require_positive(dt_anim, "dt_anim");
  require_positive(dt_sim, "dt_sim");
  require_range(dt_sim, 0.0, kMaxStepSeconds, "dt_sim");
  if (time_ + dt_sim > kMaxSimulatedSeconds) {
    throw Error("step: the simulated time would exceed the limit " +
                format_number(kMaxSimulatedSeconds) + " s (time " + format_number(time_) +
                " s, dt_sim " + format_number(dt_sim) + " s)");
  }
  const int n = model_.dof_count();
  q_start_ = q_;
  // The frame's box: joint range intersected with q0 +- v_max dt_anim. A start outside the
  // range is pulled back at most at v_max.
  const double reach = options_.v_max * dt_anim;
  frame_.iterations = 0;
  frame_.converged = false;
  report_.active_guards.clear();
  try {
    // No dofs: nothing to move and no task can exist (a level may not have more rows than
    // there are dofs), so the frame is converged without an IK step.
    if (n == 0) frame_.converged = true;
    for (int it = 0; n > 0 && it < options_.max_iterations; ++it) {
      for (int d = 0; d < n; ++d) {
        const Dof& dof = model_.dof(d);
        double lo = std::max(dof.q_min, q_start_[d] - reach);
        double hi = std::min(dof.q_max, q_start_[d] + reach);
        if (lo > hi)
          lo = hi = q_start_[d] > dof.q_max ? std::max(dof.q_max, q_start_[d] - reach)
                                            : std::min(dof.q_min, q_start_[d] + reach);
        lower_[d] = lo - q_[d];
        upper_[d] = hi - q_[d];
      }
      bool tasks_met = false;
      const double moved = ik_iteration(lower_, upper_, it == 0, &tasks_met);
      ++frame_.iterations;
      if (tasks_met && moved <= options_.tolerance) {
        frame_.converged = true;
        break;
      }
    }
    frame_.active_guards.clear();
    for (int c : report_.active_guards) frame_.active_guards.push_back(guard_half_joint_[c]);
    std::sort(frame_.active_guards.begin(), frame_.active_guards.end());
    evaluate_outputs();
    bank_.step(muscle_held_torque(), frame_.st0.data(), dt_sim, fatigue_outputs());
  } catch (...) {
    q_ = q_start_;  // a failed frame leaves the state as it was
    throw;
  }
  time_ += dt_sim;
  ++frame_index_;
  frame_.time = time_;
  return frame_;
}

const SimulationFrame& Simulation::evaluate() {
  evaluate_outputs();
  bank_.evaluate(muscle_held_torque(), frame_.st0.data(), fatigue_outputs());
  frame_.iterations = 0;
  frame_.converged = false;
  frame_.active_guards.clear();
  frame_.time = time_;
  return frame_;
}

}  // namespace halfjoint
