#pragma once
// Fingerprints and the byte format of saved simulation states (docs/RELIABILITY.md,
// "State format"). A state is only meaningful for the simulation that saved it: the same
// angles and histories under another skeleton, strength model, fatigue model or options
// would give silently wrong numbers. So every state carries four hashes of what it was
// saved with, and its bytes carry a checksum of themselves; restoring refuses a mismatch
// with an Error that says which part differs.
//
// Byte image, version 2 (all values little-endian, doubles IEEE-754 binary64):
//   magic      8 bytes  "HJSIMST2"
//   fingerprint 4 x u64  XXH64 of the canonical images of skeleton, strength, fatigue,
//                        options (see the hash_* functions below)
//   angles     u64 n, n x f64
//   time       f64      simulated seconds
//   frame      i64      frames stepped
//   fatigue    u64 n, n x f64   (per half-joint, in [0, 1])
//   MA, MF, MR u64 n, n x f64 each (three-compartment pools, in [0, 1], sum 1)
//   history    u64 n, n x 48 bytes (t_now, I_now, t_step, I_step: f64; k_last, head: i64)
//   ring       u64 m, m x f64   (cumulative integrals of T on the history grid)
//   checksum   u64      XXH64 of every byte before it
#include <cstdint>
#include <string>
#include <vector>

#include "halfjoint/fatigue.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/strength.hpp"

namespace halfjoint {

struct SimulationOptions;
struct SimulationState;

// XXH64 hashes of what a state was saved with.
struct StateFingerprint {
  std::uint64_t skeleton = 0;  // bones (name, parent, head, tail, mass, com), dofs (axis, limits)
  std::uint64_t strength = 0;  // table rows, population, gravity direction, assignments
  std::uint64_t fatigue = 0;   // FatigueParams of every half-joint
  std::uint64_t options = 0;   // SimulationOptions without the fatigue part
  bool operator==(const StateFingerprint& o) const {
    return skeleton == o.skeleton && strength == o.strength && fatigue == o.fatigue &&
           options == o.options;
  }
  bool operator!=(const StateFingerprint& o) const { return !(*this == o); }
};

std::uint64_t hash_skeleton(const Skeleton& model);
std::uint64_t hash_strength(const StrengthModel& strength);
std::uint64_t hash_fatigue(const std::vector<FatigueParams>& params);
std::uint64_t hash_options(const SimulationOptions& options);

// Throws Error("restore_state: the state was saved with a different <part> ...") naming
// every part that differs.
void check_fingerprint(const StateFingerprint& saved, const StateFingerprint& current);

// The byte image above: its size, written into `out` (encoded_state_size bytes; e.g. a
// Python bytes object, so the image is written once), or as a string.
std::size_t encoded_state_size(const Eigen::VectorXd& angles, const FatigueBank::State& bank);
void encode_state(char* out, const Eigen::VectorXd& angles, double time, std::int64_t frame,
                  const FatigueBank::State& bank, const StateFingerprint& fingerprint);
std::string encode_state(const Eigen::VectorXd& angles, double time, std::int64_t frame,
                         const FatigueBank::State& bank, const StateFingerprint& fingerprint);
// Checks magic, length and checksum (Error "restore_state: ... corrupted ...") and parses
// into `out`, reusing its storage; the values themselves are range-checked by
// Simulation::restore_state.
void decode_state(const char* data, std::size_t size, SimulationState& out);
SimulationState decode_state(const std::string& bytes);

}  // namespace halfjoint
