// Fingerprints and the byte image of saved states (state_format.hpp).
#include "halfjoint/state_format.hpp"

#include <cstring>

#include "halfjoint/errors.hpp"
#include "halfjoint/hash.hpp"
#include "halfjoint/simulation.hpp"

namespace halfjoint {
namespace {

constexpr char kStateMagic[8] = {'H', 'J', 'S', 'I', 'M', 'S', 'T', '2'};
constexpr char kOldStateMagic[8] = {'H', 'J', 'S', 'I', 'M', 'S', 'T', '1'};

static_assert(sizeof(detail::HistoryCursor) == 48, "history cursors are stored as 48 bytes");

void vec3(CanonicalImage& img, const Vec3& v) {
  img.f64(v.x());
  img.f64(v.y());
  img.f64(v.z());
}

void optional_f64(CanonicalImage& img, const std::optional<double>& v) {
  img.u64(v.has_value() ? 1 : 0);
  img.f64(v.value_or(0.0));
}

// Writes into a buffer of the exact size (encoded_state_size).
struct Writer {
  char* p;
  template <class T>
  void put(const T& v) {
    std::memcpy(p, &v, sizeof(T));
    p += sizeof(T);
  }
  template <class T>
  void put_array(const T* data, std::uint64_t n) {
    put(n);
    if (n > 0) std::memcpy(p, data, n * sizeof(T));
    p += n * sizeof(T);
  }
};

struct Reader {
  const char* in;
  std::size_t pos;
  std::size_t end;  // the checksum starts here

  template <class T>
  T get() {
    if (end - pos < sizeof(T)) throw Error("restore_state: truncated state");
    T v;
    std::memcpy(&v, in + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  template <class T>
  void get_array(std::vector<T>& out) {
    const auto n = get<std::uint64_t>();
    if (n > (end - pos) / sizeof(T)) throw Error("restore_state: truncated state");
    out.resize(n);
    if (n > 0) std::memcpy(out.data(), in + pos, n * sizeof(T));
    pos += n * sizeof(T);
  }
};

}  // namespace

std::uint64_t hash_skeleton(const Skeleton& model) {
  CanonicalImage img;
  img.tag("skeleton");
  img.u64(static_cast<std::uint64_t>(model.bone_count()));
  for (const Bone& b : model.bones()) {
    img.str(b.name);
    img.i64(b.parent);
    vec3(img, b.head);
    vec3(img, b.tail);
    img.f64(b.mass);
    img.f64(b.com);
    if (b.com_point) {  // only when set: the hashes of skeletons without one stay the same
      img.tag("com_point");
      vec3(img, *b.com_point);
    }
    if (b.torque_frame) {  // likewise: it changes which half-joint holds what (MODEL.md 1.1)
      img.tag("torque_frame");
      vec3(img, b.torque_frame->neutral);
      for (const Vec3& e : b.torque_frame->axes) vec3(img, e);
    }
    img.i64(b.dof_count);
  }
  img.u64(static_cast<std::uint64_t>(model.dof_count()));
  for (const Dof& d : model.dofs()) {
    img.i64(d.bone);
    vec3(img, d.axis);
    img.f64(d.q_min);
    img.f64(d.q_max);
  }
  return img.hash();
}

std::uint64_t hash_strength(const StrengthModel& strength) {
  CanonicalImage img;
  img.tag("strength");
  const StrengthTable& table = strength.table();
  img.u64(table.rows().size());
  for (const StrengthRow& row : table.rows()) {
    img.str(row.action);
    img.i64(static_cast<int>(row.sex));
    img.i64(static_cast<int>(row.curve));
    img.str(row.base);
    for (double p : row.p) img.f64(p);
  }
  const Population& p = strength.population();
  img.i64(static_cast<int>(p.sex));
  img.f64(p.percentile);
  img.f64(p.scale);
  optional_f64(img, p.body_mass);
  optional_f64(img, p.height);
  vec3(img, strength.gravity_direction());
  img.u64(static_cast<std::uint64_t>(strength.half_joint_count()));
  for (int h = 0; h < strength.half_joint_count(); ++h) {
    const StrengthAssignment& a = strength.assignment(h);
    img.str(strength.action(h));  // "passive" and "constant" are not in the assignment
    img.str(a.action);
    img.i64(a.proximal);
    img.i64(a.distal);
    img.i64(a.dof);
    img.f64(a.sign);
    img.f64(a.offset_deg);
    img.f64(a.scale);
    optional_f64(img, a.constant);
  }
  return img.hash();
}

std::uint64_t hash_fatigue(const std::vector<FatigueParams>& params) {
  CanonicalImage img;
  img.tag("fatigue");
  img.u64(params.size());
  for (const FatigueParams& p : params) {
    img.i64(static_cast<int>(p.factors));
    img.i64(static_cast<int>(p.integrator));
    img.f64(p.w_rest);
    img.f64(p.w_load);
    img.i64(static_cast<int>(p.curve.kind));
    img.i64(static_cast<int>(p.curve.region));
    img.i64(static_cast<int>(p.model));
    const ThreeCompartmentParams& t = p.three_compartment;
    for (double v : {t.F, t.R, t.r, t.LD, t.LR, t.max_substep}) img.f64(v);
    img.f64(p.bin_width);
  }
  return img.hash();
}

std::uint64_t hash_options(const SimulationOptions& o) {
  CanonicalImage img;
  img.tag("options");
  for (double v : {o.f_guard, o.beta, o.comfort_k, o.v_max, o.tolerance, o.ik.damping,
                   o.ik.rank_tolerance, o.ik.comfort_gain, o.ik.comfort_max_step,
                   o.max_position_error, o.max_orientation_error, o.max_step}) {
    img.f64(v);
  }
  img.u64(o.guards ? 1 : 0);
  img.u64(o.comfort ? 1 : 0);
  img.u64(o.ik.reference_svd ? 1 : 0);
  img.i64(static_cast<int>(o.guard_activation));
  img.i64(o.max_iterations);
  return img.hash();
}

void check_fingerprint(const StateFingerprint& saved, const StateFingerprint& current) {
  std::string parts;
  auto differs = [&](std::uint64_t a, std::uint64_t b, const char* name) {
    if (a != b) parts += std::string(parts.empty() ? "" : ", ") + name;
  };
  differs(saved.skeleton, current.skeleton, "skeleton (bones, axes, limits, masses)");
  differs(saved.strength, current.strength, "strength model");
  differs(saved.fatigue, current.fatigue, "fatigue model");
  differs(saved.options, current.options, "options");
  if (!parts.empty()) {
    throw Error("restore_state: the state was saved by a simulation with a different " + parts +
                "; it cannot be restored into this one");
  }
}

std::size_t encoded_state_size(const Eigen::VectorXd& angles, const FatigueBank::State& bank) {
  const std::size_t n = bank.fatigue.size();
  return sizeof(kStateMagic) + 4 * sizeof(std::uint64_t)            // magic, fingerprint
         + 8 + 8 * static_cast<std::size_t>(angles.size())          // angles
         + 8 + 8                                                    // time, frame
         + 4 * (8 + 8 * n)                                          // fatigue, MA, MF, MR
         + 8 + sizeof(detail::HistoryCursor) * bank.history.size()  // history cursors
         + 8 + 8 * bank.ring.size()                                 // ring
         + 8;                                                       // checksum
}

void encode_state(char* out, const Eigen::VectorXd& angles, double time, std::int64_t frame,
                  const FatigueBank::State& bank, const StateFingerprint& fingerprint) {
  Writer w{out};
  std::memcpy(w.p, kStateMagic, sizeof(kStateMagic));
  w.p += sizeof(kStateMagic);
  w.put(fingerprint.skeleton);
  w.put(fingerprint.strength);
  w.put(fingerprint.fatigue);
  w.put(fingerprint.options);
  w.put_array(angles.data(), static_cast<std::uint64_t>(angles.size()));
  w.put(time);
  w.put(frame);
  w.put_array(bank.fatigue.data(), bank.fatigue.size());
  w.put_array(bank.MA.data(), bank.MA.size());
  w.put_array(bank.MF.data(), bank.MF.size());
  w.put_array(bank.MR.data(), bank.MR.size());
  w.put_array(bank.history.data(), bank.history.size());
  w.put_array(bank.ring.data(), bank.ring.size());
  w.put(xxh64(out, static_cast<std::size_t>(w.p - out)));
}

std::string encode_state(const Eigen::VectorXd& angles, double time, std::int64_t frame,
                         const FatigueBank::State& bank, const StateFingerprint& fingerprint) {
  std::string out(encoded_state_size(angles, bank), '\0');
  encode_state(out.data(), angles, time, frame, bank, fingerprint);
  return out;
}

void decode_state(const char* data, std::size_t size, SimulationState& out) {
  constexpr std::size_t kHeader = sizeof(kStateMagic) + 4 * sizeof(std::uint64_t);
  if (size >= sizeof(kOldStateMagic) &&
      std::memcmp(data, kOldStateMagic, sizeof(kOldStateMagic)) == 0) {
    throw Error(
        "restore_state: a state of the old format HJSIMST1 (no fingerprint or checksum); "
        "save it again");
  }
  if (size < kHeader + sizeof(std::uint64_t) ||
      std::memcmp(data, kStateMagic, sizeof(kStateMagic)) != 0) {
    throw Error("restore_state: not a saved simulation state");
  }
  // The checksum first: a corrupted state is reported as such, not as whatever its
  // damaged counts or values happen to say.
  const std::size_t body = size - sizeof(std::uint64_t);
  std::uint64_t stored;
  std::memcpy(&stored, data + body, sizeof stored);
  if (xxh64(data, body) != stored) {
    throw Error("restore_state: the state is corrupted or truncated (checksum mismatch)");
  }
  Reader r{data, sizeof(kStateMagic), body};
  out.fingerprint.skeleton = r.get<std::uint64_t>();
  out.fingerprint.strength = r.get<std::uint64_t>();
  out.fingerprint.fatigue = r.get<std::uint64_t>();
  out.fingerprint.options = r.get<std::uint64_t>();
  const auto n = r.get<std::uint64_t>();
  if (n > (body - r.pos) / sizeof(double)) throw Error("restore_state: truncated state");
  out.angles.resize(static_cast<Eigen::Index>(n));
  if (n > 0) std::memcpy(out.angles.data(), data + r.pos, n * sizeof(double));
  r.pos += n * sizeof(double);
  out.time = r.get<double>();
  out.frame = r.get<std::int64_t>();
  r.get_array(out.fatigue.fatigue);
  r.get_array(out.fatigue.MA);
  r.get_array(out.fatigue.MF);
  r.get_array(out.fatigue.MR);
  r.get_array(out.fatigue.history);
  r.get_array(out.fatigue.ring);
  if (r.pos != body) throw Error("restore_state: trailing bytes in the state");
}

SimulationState decode_state(const std::string& bytes) {
  SimulationState s;
  decode_state(bytes.data(), bytes.size(), s);
  return s;
}

}  // namespace halfjoint
