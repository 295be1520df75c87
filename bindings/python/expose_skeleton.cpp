// Skeleton, kinematics and static torques (MODEL.md sections 1, 2 and 8).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "convert.hpp"
#include "expose.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/static_torques.hpp"
#include "skeleton_handle.hpp"

namespace halfjoint::python {
namespace {

LoadCase to_load_case(const Skeleton& model, const py::iterable& loads, const py::handle& gravity,
                      const py::iterable& supports, const std::string& split = "resultant") {
  LoadCase lc;
  lc.split = parse_support_split(split);
  lc.gravity = to_vec3(gravity, "gravity");
  size_t k = 0;
  for (const py::handle& item : loads) {
    const std::string who = "loads[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 3) throw Error(who + ": expected (bone, point, force)");
    lc.loads.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point"),
                        to_vec3(t[2], who + " force")});
  }
  k = 0;
  for (const py::handle& item : supports) {
    const std::string who = "supports[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 2) throw Error(who + ": expected (bone, point)");
    lc.supports.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point")});
  }
  validate(model, lc);
  return lc;
}

int add_bone(SkeletonHandle& sk, const std::string& name, int parent, const py::handle& head,
             const py::handle& tail, const py::iterable& axes, const py::object& limits,
             double mass, double com, const py::object& com_point) {
  BoneSpec spec;
  spec.name = name;
  spec.parent = parent;
  const std::string who = "bone '" + name + "'";
  spec.head = to_vec3(head, who + ": head");
  spec.tail = to_vec3(tail, who + ": tail");
  size_t j = 0;
  for (const py::handle& a : axes) {
    spec.axes.push_back(to_vec3(a, who + ": axis " + std::to_string(j++)));
  }
  if (!limits.is_none()) {
    j = 0;
    for (const py::handle& item : limits) {
      auto pair = py::reinterpret_borrow<py::sequence>(item);
      if (pair.size() != 2) {
        throw Error(who + ": limits[" + std::to_string(j) + "] must be (min, max)");
      }
      spec.limits.emplace_back(pair[0].cast<double>(), pair[1].cast<double>());
      ++j;
    }
  }
  spec.mass = mass;
  spec.com = com;
  if (!com_point.is_none()) spec.com_point = to_vec3(com_point, who + ": com_point");
  const int index = sk.model.add_bone(spec);
  sk.angles.conservativeResize(sk.model.dof_count());
  sk.angles.tail(sk.model.dof_count() - sk.model.bone(index).first_dof).setZero();
  sk.evaluated = false;
  return index;
}

// ---- per-bone and per-dof arrays
std::vector<std::string> bone_names(const SkeletonHandle& sk) {
  std::vector<std::string> names;
  names.reserve(sk.model.bones().size());
  for (const Bone& b : sk.model.bones()) names.push_back(b.name);
  return names;
}

Eigen::VectorXi bone_parents(const SkeletonHandle& sk) {
  Eigen::VectorXi p(sk.model.bone_count());
  for (int b = 0; b < sk.model.bone_count(); ++b) p[b] = sk.model.bone(b).parent;
  return p;
}

Eigen::VectorXd bone_masses(const SkeletonHandle& sk) {
  Eigen::VectorXd m(sk.model.bone_count());
  for (int b = 0; b < sk.model.bone_count(); ++b) m[b] = sk.model.bone(b).mass;
  return m;
}

Eigen::VectorXi dof_bones(const SkeletonHandle& sk) {
  Eigen::VectorXi b(sk.model.dof_count());
  for (int d = 0; d < sk.model.dof_count(); ++d) b[d] = sk.model.dof(d).bone;
  return b;
}

Eigen::VectorXi dof_axis_index(const SkeletonHandle& sk) {
  Eigen::VectorXi j(sk.model.dof_count());
  for (int d = 0; d < sk.model.dof_count(); ++d) j[d] = sk.model.dof(d).index;
  return j;
}

Eigen::MatrixX2d dof_limits(const SkeletonHandle& sk) {
  Eigen::MatrixX2d l(sk.model.dof_count(), 2);
  for (int d = 0; d < sk.model.dof_count(); ++d) {
    l(d, 0) = sk.model.dof(d).q_min;
    l(d, 1) = sk.model.dof(d).q_max;
  }
  return l;
}

// ---- forward kinematics results and Jacobians at the current angles
py::array_t<double> bone_rotations(SkeletonHandle& sk) {
  const Workspace& ws = sk.evaluated_workspace();
  py::array_t<double> out(
      {static_cast<py::ssize_t>(ws.rotation.size()), py::ssize_t{3}, py::ssize_t{3}});
  auto r = out.mutable_unchecked<3>();
  for (size_t b = 0; b < ws.rotation.size(); ++b) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(b, i, j) = ws.rotation[b](i, j);
    }
  }
  return out;
}

Eigen::MatrixXd bone_point_jacobian(SkeletonHandle& sk, const py::handle& bone,
                                    const py::handle& point) {
  const int b = to_bone_index(sk.model, bone, "point_jacobian");
  Eigen::MatrixXd J(3, sk.model.dof_count());
  point_jacobian(sk.model, sk.evaluated_workspace(), b, to_vec3(point, "point"), J);
  return J;
}

Eigen::MatrixXd bone_orientation_jacobian(SkeletonHandle& sk, const py::handle& bone) {
  const int b = to_bone_index(sk.model, bone, "orientation_jacobian");
  Eigen::MatrixXd J(3, sk.model.dof_count());
  orientation_jacobian(sk.model, sk.evaluated_workspace(), b, J);
  return J;
}

Eigen::MatrixXd skeleton_com_jacobian(SkeletonHandle& sk) {
  Eigen::MatrixXd J(3, sk.model.dof_count());
  center_of_mass_jacobian(sk.model, sk.evaluated_workspace(), J);
  return J;
}

// ---- static torques (MODEL.md 2)
Eigen::VectorXd skeleton_load_torques(SkeletonHandle& sk, const py::iterable& loads,
                                      const py::handle& gravity, const py::iterable& supports,
                                      const std::string& split) {
  const LoadCase lc = to_load_case(sk.model, loads, gravity, supports, split);
  Eigen::VectorXd tau(sk.model.dof_count());
  load_torques(sk.model, sk.evaluated_workspace(), lc, tau);
  return tau;
}

Eigen::VectorXd skeleton_muscle_torques(SkeletonHandle& sk, const py::iterable& loads,
                                        const py::handle& gravity, const py::iterable& supports,
                                        const std::string& split) {
  const LoadCase lc = to_load_case(sk.model, loads, gravity, supports, split);
  Eigen::VectorXd tau(sk.model.dof_count());
  muscle_torques(sk.model, sk.evaluated_workspace(), lc, tau);
  return tau;
}

auto skeleton_support_shares(SkeletonHandle& sk, const py::iterable& supports,
                             const py::iterable& loads, const py::handle& gravity,
                             const std::string& split) {
  const LoadCase lc = to_load_case(sk.model, loads, gravity, supports, split);
  return support_shares(sk.model, sk.evaluated_workspace(), lc);
}

py::dict skeleton_support_split(SkeletonHandle& sk, const py::iterable& supports,
                                const py::iterable& loads, const py::handle& gravity,
                                const std::string& split) {
  const LoadCase lc = to_load_case(sk.model, loads, gravity, supports, split);
  const SupportShares s = split_supports(sk.model, sk.evaluated_workspace(), lc);
  py::dict d;
  d["shares"] = std::vector<double>(s.share.begin(), s.share.begin() + s.count);
  d["t"] = s.t;
  d["t_unclamped"] = s.t_unclamped;
  d["tipping"] = s.tipping;
  d["degenerate"] = s.degenerate;
  d["floor_point"] = Eigen::Vector2d(s.floor_point);
  return d;
}

py::dict support_split_docs() {
  py::dict d;
  for (const SupportSplitEntry& e : kSupportSplits) d[e.name] = e.doc;
  return d;
}

// ---- inertia (inverse dynamics only)
void set_bone_inertia(SkeletonHandle& sk, const py::handle& bone, const py::object& inertia) {
  const int b = to_bone_index(sk.model, bone, "set_inertia");
  if (inertia.is_none()) {
    sk.model.set_inertia(b, std::nullopt);
    return;
  }
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(inertia);
  if (!a || a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) {
    throw Error("set_inertia: bone '" + sk.model.bone(b).name +
                "': expected a 3 x 3 matrix or None");
  }
  Mat3 I;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) I(i, j) = a.at(i, j);
  }
  sk.model.set_inertia(b, I);
}

void set_bone_torque_frame(SkeletonHandle& sk, const py::handle& bone, const py::object& neutral,
                           const py::object& axes) {
  const int b = to_bone_index(sk.model, bone, "set_torque_frame");
  sk.evaluated = false;
  if (neutral.is_none()) {
    sk.model.set_torque_frame(b, std::nullopt);
    return;
  }
  const std::string who = "set_torque_frame: bone '" + sk.model.bone(b).name + "'";
  TorqueFrame frame;
  frame.neutral = to_vec3(neutral, who + ": neutral");
  size_t k = 0;
  for (const py::handle& a : py::reinterpret_borrow<py::iterable>(axes)) {
    if (k == 3) throw Error(who + ": expected 3 axes");
    frame.axes[k] = to_vec3(a, who + ": axis " + std::to_string(k));
    ++k;
  }
  if (k != 3) throw Error(who + ": expected 3 axes, got " + std::to_string(k));
  sk.model.set_torque_frame(b, frame);
}

Mat3 bone_rest_inertia(const SkeletonHandle& sk, const py::handle& bone) {
  return Mat3(rest_inertia(sk.model.bone(to_bone_index(sk.model, bone, "rest_inertia"))));
}

Eigen::VectorXd half_joint_torques(const py::handle& tau_muscle) {
  const Eigen::VectorXd tau = to_vector(tau_muscle, -1, "tau_muscle");
  Eigen::VectorXd out(2 * tau.size());
  split_half_joints(tau, out);
  return out;
}

}  // namespace

void expose_skeleton(py::module_& m) {
  py::class_<SkeletonHandle>(m, "Skeleton",
                             "Armature-like skeleton: bones with 0-3 rotational dofs, masses, "
                             "evaluated at the angles last set (MODEL.md 8).")
      .def(py::init<>())
      .def("add_bone", &add_bone, py::arg("name"), py::arg("parent"), py::arg("head"),
           py::arg("tail"), py::arg("axes"), py::arg("limits") = py::none(), py::arg("mass") = 0.0,
           py::arg("com") = 0.5, py::arg("com_point") = py::none(),
           "Adds a bone; returns its index. Axes in armature space at rest, outermost first. "
           "com: centre of mass as a fraction head -> tail; com_point (rest armature space, "
           "metres, carried with the bone) replaces it when given.")
      .def(
          "set_angles",
          [](SkeletonHandle& sk, const py::handle& q) {
            sk.angles = to_vector(q, sk.model.dof_count(), "angles");
            sk.evaluated = false;
          },
          py::arg("q"), "Joint angles (n_dofs,), radians, bones in order, axes in order.")
      .def_property_readonly("angles", [](const SkeletonHandle& sk) { return sk.angles; })
      .def(
          "set_mass",
          [](SkeletonHandle& sk, const py::handle& bone, double mass, double com) {
            sk.model.set_mass(to_bone_index(sk.model, bone, "set_mass"), mass, com);
            sk.evaluated = false;
          },
          py::arg("bone"), py::arg("mass"), py::arg("com") = 0.5)
      .def(
          "set_com_point",
          [](SkeletonHandle& sk, const py::handle& bone, const py::object& point) {
            const int b = to_bone_index(sk.model, bone, "set_com_point");
            std::optional<Vec3> p;
            if (!point.is_none()) {
              p = to_vec3(point, "bone '" + sk.model.bone(b).name + "': com_point");
            }
            sk.model.set_com_point(b, p);
            sk.evaluated = false;
          },
          py::arg("bone"), py::arg("point") = py::none(),
          "Rest centre-of-mass point of a bone (armature space, metres), replacing its com "
          "fraction; None: the fraction applies again.")
      .def_property_readonly("n_bones",
                             [](const SkeletonHandle& sk) { return sk.model.bone_count(); })
      .def_property_readonly("n_dofs",
                             [](const SkeletonHandle& sk) { return sk.model.dof_count(); })
      .def_property_readonly("n_half_joints",
                             [](const SkeletonHandle& sk) { return sk.model.half_joint_count(); })
      .def_property_readonly("total_mass",
                             [](const SkeletonHandle& sk) { return sk.model.total_mass(); })
      .def_property_readonly("bone_names", &bone_names)
      .def_property_readonly("parents", &bone_parents)
      .def_property_readonly("masses", &bone_masses)
      .def_property_readonly("dof_bones", &dof_bones)
      .def_property_readonly("dof_axis_index", &dof_axis_index)
      .def_property_readonly("limits", &dof_limits)
      .def(
          "bone_index",
          [](const SkeletonHandle& sk, const std::string& name) {
            return sk.model.bone_index(name);
          },
          py::arg("name"))
      // Forward kinematics results at the current angles (armature space, metres).
      .def("heads", [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().head); })
      .def("tails", [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().tail); })
      .def("centers_of_mass",
           [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().com); })
      .def("dof_axes", [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().axis); })
      .def("dof_origins", [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().origin); })
      .def("bone_rotations", &bone_rotations)
      .def("center_of_mass",
           [](SkeletonHandle& sk) { return Vec3(sk.evaluated_workspace().center_of_mass); })
      .def("point_jacobian", &bone_point_jacobian, py::arg("bone"), py::arg("point"),
           "Linear Jacobian (3, n_dofs) of a point fixed to the bone, at its current position.")
      .def("orientation_jacobian", &bone_orientation_jacobian, py::arg("bone"))
      .def("center_of_mass_jacobian", &skeleton_com_jacobian)
      .def("load_torques", &skeleton_load_torques, py::arg("loads") = py::list(),
           py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81), py::arg("supports") = py::list(),
           py::arg("split") = "resultant", "Load torque per dof (MODEL.md 2), N m.")
      .def("muscle_torques", &skeleton_muscle_torques, py::arg("loads") = py::list(),
           py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81), py::arg("supports") = py::list(),
           py::arg("split") = "resultant",
           "Muscle torque per dof, tau_m = -tau_load (MODEL.md 2), N m. loads: [(bone, point, "
           "force)], supports: [(bone, point)], current pose, armature space. split (two "
           "supports): 'resultant' (t from the vertical resultant of weights and loads) or "
           "'segment_mass' (t from the segments' centre of mass).")
      .def("support_shares", &skeleton_support_shares, py::arg("supports"),
           py::arg("loads") = py::list(), py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81),
           py::arg("split") = "resultant", "Share of the ground reaction per support (MODEL.md 2).")
      .def("set_inertia", &set_bone_inertia, py::arg("bone"), py::arg("inertia"),
           "Rotational inertia of a bone about its centre of mass, kg m^2, rest armature axes "
           "(inverse dynamics only); None: the slender-rod default m L^2 / 12 across the bone.")
      .def("rest_inertia", &bone_rest_inertia, py::arg("bone"))
      .def("set_torque_frame", &set_bone_torque_frame, py::arg("bone"), py::arg("neutral"),
           py::arg("axes") = py::none(),
           "Muscle-torque frame of a bone with 3 dofs (MODEL.md 1.1): its dofs' torques are "
           "the joint moment's components on axes (3 unit vectors, rest armature space, at the "
           "neutral direction `neutral`) swung onto the bone. neutral=None: the dofs' own axes.")
      .def(
          "torque_axes",
          [](SkeletonHandle& sk) { return stack(sk.evaluated_workspace().torque_axis); },
          "The axis each dof's muscle torque is about at the current pose (n_dofs, 3).")
      .def("support_split", &skeleton_support_split, py::arg("supports"),
           py::arg("loads") = py::list(), py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81),
           py::arg("split") = "resultant",
           "The two-support split (MODEL.md 2): dict of shares, t (clamped), t_unclamped, "
           "tipping (t_unclamped outside [0, 1]: the pose would tip over), degenerate and the "
           "floor point (x, y) t comes from. t, t_unclamped are NaN with fewer than two.");

  m.attr("SUPPORT_SPLITS") = support_split_docs();

  m.def("half_joint_torques", &half_joint_torques, py::arg("tau_muscle"),
        "Half-joint torques (2 n,): d+ at 2d carries max(tau, 0), d- at 2d+1 max(-tau, 0).");
}

}  // namespace halfjoint::python
