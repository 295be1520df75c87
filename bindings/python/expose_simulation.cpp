// Python surface of the fatigue-aware prioritized IK and the per-frame loop (MODEL.md 5;
// simulation.hpp). Only conversions live here.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <optional>

#include "convert.hpp"
#include "expose.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/sizes.hpp"
#include "halfjoint/strength.hpp"
#include "simulation_options.hpp"
#include "skeleton_handle.hpp"

namespace halfjoint::python {
namespace {

using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

Mat3 to_rotation(const py::handle& value, const std::string& what) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  if (!a || a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) {
    throw Error(what + ": expected a 3 x 3 rotation matrix");
  }
  Mat3 R = Eigen::Map<const RowMatrix3>(a.data());
  if (!R.allFinite()) throw Error(what + " must be finite");
  return R;
}

Eigen::Vector2d to_vec2(const py::handle& value, const std::string& what) {
  const Eigen::VectorXd v = to_vector(value, 2, what);
  return Eigen::Vector2d(v[0], v[1]);
}

std::vector<PointLoad> to_loads(const Skeleton& model, const py::handle& loads) {
  std::vector<PointLoad> out;
  size_t k = 0;
  for (const py::handle& item : loads) {
    const std::string who = "loads[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 3) throw Error(who + ": expected (bone, rest_point, force)");
    out.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point"),
                   to_vec3(t[2], who + " force")});
  }
  return out;
}

std::vector<Support> to_supports(const Skeleton& model, const py::handle& supports) {
  std::vector<Support> out;
  size_t k = 0;
  for (const py::handle& item : supports) {
    const std::string who = "supports[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 2) throw Error(who + ": expected (bone, rest_point)");
    out.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point")});
  }
  return out;
}

py::array_t<bool> bools(const Eigen::Array<bool, Eigen::Dynamic, 1>& a) {
  py::array_t<bool> out(a.size());
  std::copy(a.data(), a.data() + a.size(), out.mutable_data());
  return out;
}

py::dict frame_dict(const SimulationFrame& f) {
  py::dict d;
  d["angles"] = f.angles;
  d["muscle_torque"] = f.muscle_torque;
  d["torque"] = f.torque;
  d["st0"] = f.st0;
  d["strength"] = f.strength;
  d["normalized_torque"] = f.normalized_torque;
  d["mht"] = f.mht;
  d["fatigue_factor"] = f.fatigue_factor;
  d["recovery_factor"] = f.recovery_factor;
  d["mean_normalized_torque"] = f.mean_normalized_torque;
  d["window"] = f.window;
  d["mdr"] = f.mdr;
  d["fatigue"] = f.fatigue;
  d["overloaded"] = bools(f.overloaded);
  d["exhausted"] = bools(f.exhausted);
  d["passive"] = bools(f.passive);
  d["task_errors"] = f.task_errors;
  d["dof_origins"] = stack(f.dof_origins);  // (n_dofs, 3) armature space, final pose
  d["dof_axes"] = stack(f.dof_axes);
  d["bone_heads"] = stack(f.bone_heads);  // (n_bones, 3) armature space, final pose
  d["bone_tails"] = stack(f.bone_tails);
  d["iterations"] = f.iterations;
  d["converged"] = f.converged;
  d["time"] = f.time;
  d["active_guards"] =
      py::array_t<int>(signed_size(f.active_guards.size()), f.active_guards.data());
  d["support_t"] = f.support_t;
  d["support_t_unclamped"] = f.support_t_unclamped;
  d["tipping"] = f.tipping;
  return d;
}

void set_target(Simulation& sim, int id, const py::object& target) {
  const Task& t = sim.task(id);  // checks the id
  const std::string who = "task " + std::to_string(id) + " target";
  switch (t.kind) {
    case TaskKind::Position:
      if (target.is_none()) throw Error(who + ": a position task needs a target");
      sim.set_position_target(id, to_vec3(target, who));
      break;
    case TaskKind::Orientation:
      if (target.is_none()) throw Error(who + ": an orientation task needs a target");
      sim.set_orientation_target(id, to_rotation(target, who));
      break;
    case TaskKind::CenterOfMass:
      sim.set_com_target(id, target.is_none()
                                 ? std::nullopt
                                 : std::optional<Eigen::Vector2d>(to_vec2(target, who)));
      break;
  }
}

std::unique_ptr<Simulation> make_simulation(SkeletonHandle& skeleton, const py::object& strength,
                                            const py::kwargs& kw) {
  const SimulationOptions options = parse_simulation_options(kw);
  std::optional<StrengthModel> sm;
  if (!strength.is_none()) {
    StrengthModel copy = strength.cast<const StrengthModel&>();
    copy.sync(skeleton.model);
    sm = std::move(copy);
  }
  return std::make_unique<Simulation>(skeleton.model, std::move(sm), options);
}

// A position task's target where the point is now (None given).
Vec3 current_point(const Simulation& sim, int bone, const Vec3& point) {
  Workspace ws(sim.skeleton());
  forward_kinematics(sim.skeleton(), sim.angles(), ws);
  return transform_point(ws, bone, point);
}

Mat3 current_rotation(const Simulation& sim, int bone) {
  Workspace ws(sim.skeleton());
  forward_kinematics(sim.skeleton(), sim.angles(), ws);
  return ws.rotation[bone];
}

std::array<bool, 3> to_axes(const py::handle& axes, const std::string& who) {
  auto ax = py::reinterpret_borrow<py::sequence>(axes);
  if (ax.size() != 3) throw Error(who + ": axes must be three booleans");
  return {ax[0].cast<bool>(), ax[1].cast<bool>(), ax[2].cast<bool>()};
}

int add_position_task(Simulation& sim, const py::handle& bone, const py::handle& point,
                      int priority, const py::object& target, double weight, const py::handle& axes,
                      double tolerance, int chain_length) {
  const std::string who = "task " + std::to_string(sim.task_count());
  Task t;
  t.kind = TaskKind::Position;
  t.chain_length = chain_length;
  t.bone = to_bone_index(sim.skeleton(), bone, who);
  t.point = to_vec3(point, who + " point");
  t.axes = to_axes(axes, who);
  t.priority = priority;
  t.weight = weight;
  t.tolerance = tolerance;
  t.target_position =
      target.is_none() ? current_point(sim, t.bone, t.point) : to_vec3(target, who + " target");
  return sim.add_task(t);
}

int add_orientation_task(Simulation& sim, const py::handle& bone, int priority,
                         const py::object& target, double weight, double tolerance,
                         int chain_length) {
  const std::string who = "task " + std::to_string(sim.task_count());
  Task t;
  t.kind = TaskKind::Orientation;
  t.chain_length = chain_length;
  t.bone = to_bone_index(sim.skeleton(), bone, who);
  t.priority = priority;
  t.weight = weight;
  t.tolerance = tolerance;
  t.target_rotation =
      target.is_none() ? current_rotation(sim, t.bone) : to_rotation(target, who + " target");
  return sim.add_task(t);
}

int add_com_task(Simulation& sim, int priority, const py::object& target, double weight,
                 double tolerance) {
  const std::string who = "task " + std::to_string(sim.task_count());
  Task t;
  t.kind = TaskKind::CenterOfMass;
  t.priority = priority;
  t.weight = weight;
  t.tolerance = tolerance;
  t.target_support_centre = target.is_none();
  if (!target.is_none()) t.target_com = to_vec2(target, who + " target");
  return sim.add_task(t);
}

void set_loads(Simulation& sim, const py::object& loads, const py::handle& gravity,
               const py::object& supports) {
  LoadCase lc;
  lc.gravity = to_vec3(gravity, "gravity");
  if (!loads.is_none()) lc.loads = to_loads(sim.skeleton(), loads);
  if (!supports.is_none()) lc.supports = to_supports(sim.skeleton(), supports);
  sim.set_loads(lc);
}

Eigen::VectorXd angles(const Simulation& s) { return s.angles(); }
void set_angles(Simulation& s, const py::handle& q) {
  s.set_angles(to_vector(q, s.dof_count(), "angles"));
}
Eigen::VectorXd fatigue(const Simulation& s) {
  return Eigen::Map<const Eigen::VectorXd>(s.fatigue().data(), signed_size(s.fatigue().size()));
}
void set_fatigue(Simulation& s, const py::handle& f) {
  s.set_fatigue(to_vector(f, s.half_joint_count(), "fatigue"));
}
void set_half_joint_fatigue(Simulation& s, int h, const py::kwargs& kw) {
  s.set_half_joint_fatigue(h, parse_half_joint_fatigue(s.half_joint_fatigue(h), kw));
}
py::dict half_joint_fatigue(const Simulation& s, int h) {
  return half_joint_fatigue_dict(s.half_joint_fatigue(h));
}

// sim.step(dt_anim, dt_sim, goals, loads): new targets and loads first, then the frame
// without the GIL.
py::dict step(Simulation& s, double dt_anim, double dt_sim, const py::object& goals,
              const py::object& loads) {
  if (!goals.is_none()) {
    for (const auto& item : py::reinterpret_borrow<py::dict>(goals)) {
      set_target(s, item.first.cast<int>(), py::reinterpret_borrow<py::object>(item.second));
    }
  }
  if (!loads.is_none()) {
    LoadCase lc = s.loads();
    lc.loads = to_loads(s.skeleton(), loads);
    s.set_loads(lc);
  }
  const SimulationFrame* f;
  {
    py::gil_scoped_release release;
    f = &s.step(dt_anim, dt_sim);
  }
  return frame_dict(*f);
}

py::dict evaluate(Simulation& s) { return frame_dict(s.evaluate()); }
// Written once, straight into the bytes object (a state holds megabytes of history; each
// fresh buffer costs its page faults).
py::bytes save_state(const Simulation& s) {
  py::bytes out(nullptr, s.serialized_state_size());
  s.serialize_state(PyBytes_AsString(out.ptr()));
  return out;
}
void restore_state(Simulation& s, const py::bytes& state) {
  char* data = nullptr;
  Py_ssize_t size = 0;
  if (PyBytes_AsStringAndSize(state.ptr(), &data, &size) != 0) throw py::error_already_set();
  s.deserialize_state(data, static_cast<std::size_t>(size));  // read in place
}

}  // namespace

void expose_simulation(py::module_& m) {
  py::class_<Simulation>(m, "Simulation",
                         "Fatigue-aware prioritized IK and the per-frame fatigue loop "
                         "(MODEL.md 5). Priority 0 is solved first; loads, supports and task "
                         "points are in rest armature space, attached to their bones.")
      .def(py::init(&make_simulation), py::arg("skeleton"), py::arg("strength") = py::none(),
           "Simulation(skeleton, strength=None, **options): the options, their defaults, "
           "ranges and meanings are listed by halfjoint.options().")
      .def("add_position_task", &add_position_task, py::arg("bone"), py::arg("point"),
           py::arg("priority"), py::arg("target") = py::none(), py::arg("weight") = 1.0,
           py::arg("axes") = py::make_tuple(true, true, true), py::arg("tolerance") = 1e-3,
           py::arg("chain_length") = 0,
           "A point fixed to `bone` (rest armature space) reaches `target` (armature space; "
           "None: where it is now) on the enabled axes, moving only the `chain_length` bones "
           "from `bone` up (0: the whole chain; Blender's IK chain_count). Returns the task id.")
      .def("add_orientation_task", &add_orientation_task, py::arg("bone"), py::arg("priority"),
           py::arg("target") = py::none(), py::arg("weight") = 1.0, py::arg("tolerance") = 1e-3,
           py::arg("chain_length") = 0,
           "The bone's rotation from rest (armature space, identity = rest) reaches `target` "
           "(3 x 3; None: as it is now). Returns the task id.")
      .def(
          "add_com_task", &add_com_task, py::arg("priority"), py::arg("target") = py::none(),
          py::arg("weight") = 1.0, py::arg("tolerance") = 1e-3,
          "Centre of mass over a point of the floor plane, the plane normal to set_loads' gravity: "
          "target = floor coordinates (u, v), (x, y) when gravity is along -z; None: the centre "
          "of the supports.")
      .def("set_target", &set_target, py::arg("tid"), py::arg("target"))
      .def("set_task_enabled", &Simulation::set_task_enabled, py::arg("tid"), py::arg("flag"))
      .def_property_readonly("n_tasks", &Simulation::task_count)
      .def("set_loads", &set_loads, py::arg("loads") = py::list(),
           py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81), py::arg("supports") = py::list(),
           "loads: [(bone, rest_point, force)], supports: [(bone, rest_point)] (at most 2), "
           "points in rest armature space, attached to the bones.")
      .def_property_readonly("angles", &angles)
      .def("set_angles", &set_angles, py::arg("q"))
      .def_property_readonly("fatigue", &fatigue)
      .def("set_fatigue", &set_fatigue, py::arg("f"))
      .def("set_half_joint_fatigue", &set_half_joint_fatigue, py::arg("h"),
           "Fatigue model of half-joint h (2 d: d+, 2 d + 1: d-), from its current one: the "
           "options of halfjoint.options() marked per_half_joint: factors, integrator, "
           "w_rest, w_load, bin_width, curve ('manenica', 'rohmert', 'frey_law', ...), "
           "region ('elbow', ...: alone it selects the region's Frey-Law curve and "
           "three-compartment table), model ('paper', 'three_compartment'), "
           "three_compartment (a table name or dict(F=, R=, r=, LD=, LR=)). Fatigue levels "
           "are kept, histories restart.")
      .def("half_joint_fatigue", &half_joint_fatigue, py::arg("h"))
      .def_property_readonly("time", &Simulation::time)
      .def_property_readonly("n_dofs", &Simulation::dof_count)
      .def_property_readonly("n_half_joints", &Simulation::half_joint_count)
      .def("step", &step, py::arg("dt_anim"), py::arg("dt_sim"), py::arg("goals") = py::none(),
           py::arg("loads") = py::none(),
           "One frame: IK (speed-limited by v_max dt_anim), torques, strengths, fatigue over "
           "dt_sim seconds. goals: {tid: target}; loads: [(bone, rest_point, force)] or None "
           "(keep). Returns a dict of numpy arrays.")
      .def("evaluate", &evaluate, "The outputs at the current pose, without IK or fatigue change.")
      .def("save_state", &save_state,
           "The whole evolving state as bytes (docs/RELIABILITY.md, state format): angles, "
           "time, fatigue with its histories, a fingerprint of the skeleton, strength model, "
           "fatigue model and options, and a checksum.")
      .def("restore_state", &restore_state, py::arg("state"),
           "Restores a save_state() of this simulation. ValueError, with nothing changed, for "
           "a state of another skeleton, strength model, fatigue model or options, a damaged "
           "or truncated one, or a value out of range.");
  expose_options(m);
}

}  // namespace halfjoint::python
