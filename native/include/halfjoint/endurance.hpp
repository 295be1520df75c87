#pragma once
// Maximum holding time (endurance) curves: how long a static hold at normalized torque T
// (fraction of strength) can last. The paper's eq. (1) (Manenica 1986) is the default;
// the others are the alternatives of MODEL.md section 7 (shared/data/endurance.md).
// Every function returns seconds.
#include <cmath>
#include <string>

#include "halfjoint/named_enum.hpp"

namespace halfjoint {

enum class EnduranceCurveKind {
  Manenica,                  // paper eq. (1), MODEL.md 4.2
  Rohmert,                   // Rohmert 1960 polynomial
  RohmertConsumedEndurance,  // Rohmert, the form used by Consumed Endurance (CHI 2014)
  FreyLaw,                   // Frey-Law & Avin 2010 power model, per body region
};

// Body regions of the Frey-Law & Avin 2010 power model (Table 2).
enum class BodyRegion { General, Ankle, Trunk, Elbow, Hand, Knee, Shoulder };

struct EnduranceCurve {
  EnduranceCurveKind kind = EnduranceCurveKind::Manenica;
  BodyRegion region = BodyRegion::General;  // used by FreyLaw only
};

// Frey-Law & Avin 2010 power model ET = b0 * T^b1 seconds.
struct PowerModelCoefficients {
  double b0;
  double b1;
};

// MODEL.md 4.2, eq. (1) with T in percent: mht = exp(2.70 - 0.0448 T%) minutes, converted
// to seconds once, here. Defined for every T (never clamped): mht(0) = 892.8 s,
// mht(1) = 10.12 s. Inline: it runs twice per half-joint step.
inline double manenica_max_holding_time(double T) {
  return 60.0 * std::exp(2.70 - 0.0448 * 100.0 * T);
}

// The raw alternative curves, valid only on their stated ranges (see max_holding_time).
double rohmert_max_holding_time(double T);     // -1.5 + 2.1/T - 0.6/T^2 + 0.1/T^3 min
double rohmert_ce_max_holding_time(double T);  // 1236.5 / (100 T - 15)^0.618 - 72.5 s
double frey_law_max_holding_time(double T, BodyRegion region);  // b0 * T^b1 s
PowerModelCoefficients frey_law_coefficients(BodyRegion region);

// Range of T on which max_holding_time evaluates a curve; outside it the curve is
// evaluated at the nearest end. Manenica: the whole line (no clamping).
struct EnduranceValidity {
  double lower;
  double upper;
};
EnduranceValidity endurance_validity(EnduranceCurveKind kind);

// The curve evaluated at T clamped to endurance_validity(kind): finite and positive for
// every finite T >= 0. Throws Error if T is not finite or negative.
double max_holding_time_checked(const EnduranceCurve& curve, double T);
// Same; the default curve (eq. 1, valid T) is taken inline, the rest out of line.
inline double max_holding_time(const EnduranceCurve& curve, double T) {
  if (curve.kind == EnduranceCurveKind::Manenica && T >= 0.0 && T <= 1e300) {
    return manenica_max_holding_time(T);
  }
  return max_holding_time_checked(curve, T);
}

// Names used by the Python module and the add-on (named_enum.hpp). Unknown names throw Error
// listing the accepted ones.
inline constexpr EnumName<EnduranceCurveKind> kEnduranceCurveNames[] = {
    {"manenica", EnduranceCurveKind::Manenica, "Manenica 1986, the paper's eq. (1)"},
    {"rohmert", EnduranceCurveKind::Rohmert, "Rohmert 1960 polynomial"},
    {"rohmert_ce", EnduranceCurveKind::RohmertConsumedEndurance,
     "Rohmert as used by Consumed Endurance (CHI 2014)"},
    {"frey_law", EnduranceCurveKind::FreyLaw,
     "Frey-Law & Avin 2010 power model of the body region"},
};
inline constexpr EnumName<BodyRegion> kBodyRegionNames[] = {
    {"general", BodyRegion::General, "all joints pooled"},
    {"ankle", BodyRegion::Ankle, "ankle"},
    {"trunk", BodyRegion::Trunk, "trunk"},
    {"elbow", BodyRegion::Elbow, "elbow"},
    {"hand", BodyRegion::Hand, "hand (grip)"},
    {"grip", BodyRegion::Hand, "alias of hand"},
    {"knee", BodyRegion::Knee, "knee"},
    {"shoulder", BodyRegion::Shoulder, "shoulder"},
};
EnduranceCurveKind parse_endurance_curve_kind(const std::string& name);
BodyRegion parse_body_region(const std::string& name);
EnduranceCurve parse_endurance_curve(const std::string& curve, const std::string& region);
std::string to_string(EnduranceCurveKind kind);
std::string to_string(BodyRegion region);

}  // namespace halfjoint
