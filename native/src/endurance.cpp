// Maximum holding time curves, MODEL.md 4.2 and section 7; data in shared/data/endurance.md.
#include "halfjoint/endurance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"

namespace halfjoint {

namespace {

constexpr double kSecondsPerMinute = 60.0;  // the paper states holding times in minutes

// Rohmert's threshold: below 15 % of strength a hold is (nearly) unlimited, and the
// Rohmert and Frey-Law curves diverge there. They are only needed where the fatigue factor
// is positive (T > 0.15) for the fatigue increment, but the minimum duration of recovery
// evaluates mht at the floating average Tbar, which is near 0 at rest. We evaluate them at
// max(T, 0.15) there: Rohmert's polynomial gives 927 s and Frey-Law general 936 s, close to
// Manenica's 892.8 s at T = 0, so recovery stays comparable across curves.
constexpr double kRohmertThreshold = 0.15;
// The Consumed Endurance form has a pole at exactly 0.15 (100 T - 15 = 0); we stop it at
// 0.16 where 100 T - 15 = 1 and it gives 1164 s, the nearest finite value of the same order.
constexpr double kConsumedEnduranceFloor = 0.16;
// Both Rohmert forms turn negative just above maximum strength (polynomial at T ~ 1.09,
// CE form at T ~ 1.135); an overloaded hold keeps their value at T = 1 (6 s and 7 s).
constexpr double kRohmertCeiling = 1.0;

}  // namespace

// endurance.md, Rohmert 1960: ET = -1.5 + 2.1/T - 0.6/T^2 + 0.1/T^3 minutes (T > 0.15).
double rohmert_max_holding_time(double T) {
  const double u = 1.0 / T;
  return kSecondsPerMinute * (-1.5 + u * (2.1 + u * (-0.6 + u * 0.1)));
}

// endurance.md, Rohmert as used by Consumed Endurance: 1236.5 / (100 T - 15)^0.618 - 72.5 s.
double rohmert_ce_max_holding_time(double T) {
  return 1236.5 / std::pow(100.0 * T - 15.0, 0.618) - 72.5;
}

// endurance.md, Frey-Law & Avin 2010, Table 2 (as copied in MyoSuite's validation docs).
PowerModelCoefficients frey_law_coefficients(BodyRegion region) {
  switch (region) {
    case BodyRegion::General:
      return {21.92, -1.98};
    case BodyRegion::Ankle:
      return {34.71, -2.06};
    case BodyRegion::Trunk:
      return {22.69, -2.27};
    case BodyRegion::Elbow:
      return {17.98, -2.21};
    case BodyRegion::Hand:
      return {33.55, -1.61};
    case BodyRegion::Knee:
      return {19.38, -1.88};
    case BodyRegion::Shoulder:
      return {14.86, -1.83};
  }
  throw Error("frey_law_coefficients: unknown body region");
}

// endurance.md, Frey-Law & Avin 2010 power model: ET = b0 * T^b1 seconds.
double frey_law_max_holding_time(double T, BodyRegion region) {
  const PowerModelCoefficients c = frey_law_coefficients(region);
  return c.b0 * std::pow(T, c.b1);
}

constexpr double kFreyLawCeiling = 1e6;

EnduranceValidity endurance_validity(EnduranceCurveKind kind) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  switch (kind) {
    case EnduranceCurveKind::Manenica:
      return {-inf, inf};  // MODEL.md holds: eq. (1) is never clamped
    case EnduranceCurveKind::Rohmert:
      return {kRohmertThreshold, kRohmertCeiling};
    case EnduranceCurveKind::RohmertConsumedEndurance:
      return {kConsumedEnduranceFloor, kRohmertCeiling};
    case EnduranceCurveKind::FreyLaw:
      // Positive and decreasing for every T > 0, but b0 T^b1 underflows to 0 s for huge
      // overloads (fuzz finding: a holding time of 0 at T ~ 1e300): held at 1e6 x the
      // strength, where it is still a positive number of seconds.
      return {kRohmertThreshold, kFreyLawCeiling};
  }
  throw Error("endurance_validity: unknown curve kind");
}

double max_holding_time_checked(const EnduranceCurve& curve, double T) {
  // Checked without building a message on the hot path.
  if (!(T >= 0.0) || !std::isfinite(T)) {
    require_finite(T, "normalized torque T");
    throw Error("normalized torque T must be >= 0, got " + std::to_string(T));
  }
  const EnduranceValidity v = endurance_validity(curve.kind);
  const double t = std::clamp(T, v.lower, v.upper);
  switch (curve.kind) {
    case EnduranceCurveKind::Manenica:
      return manenica_max_holding_time(T);
    case EnduranceCurveKind::Rohmert:
      return rohmert_max_holding_time(t);
    case EnduranceCurveKind::RohmertConsumedEndurance:
      return rohmert_ce_max_holding_time(t);
    case EnduranceCurveKind::FreyLaw:
      return frey_law_max_holding_time(t, curve.region);
  }
  throw Error("max_holding_time: unknown curve kind");
}

EnduranceCurveKind parse_endurance_curve_kind(const std::string& name) {
  return parse_enum(kEnduranceCurveNames, name, "curve", "endurance curve");
}

BodyRegion parse_body_region(const std::string& name) {
  return parse_enum(kBodyRegionNames, name, "region", "body region");
}

EnduranceCurve parse_endurance_curve(const std::string& curve, const std::string& region) {
  return {parse_endurance_curve_kind(curve), parse_body_region(region)};
}

std::string to_string(EnduranceCurveKind kind) { return enum_name(kEnduranceCurveNames, kind); }
std::string to_string(BodyRegion region) { return enum_name(kBodyRegionNames, region); }

}  // namespace halfjoint
