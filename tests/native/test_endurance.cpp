// Maximum holding time curves: MODEL.md 4.2 check values and the endurance-time table of
// shared/data/endurance.md.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "halfjoint/endurance.hpp"
#include "halfjoint/errors.hpp"

namespace halfjoint {
namespace {

TEST(Endurance, ManenicaCheckValues) {
  // MODEL.md 4.2: T is a fraction, eq. (1) takes percent, the paper's minutes become s.
  EXPECT_NEAR(manenica_max_holding_time(0.0), 892.8, 0.05);
  EXPECT_NEAR(manenica_max_holding_time(0.15), 455.9, 0.05);
  EXPECT_NEAR(manenica_max_holding_time(0.5), 95.04, 0.005);
  EXPECT_NEAR(manenica_max_holding_time(1.0), 10.12, 0.005);
  const EnduranceCurve manenica;  // the default curve
  EXPECT_DOUBLE_EQ(max_holding_time(manenica, 0.5), manenica_max_holding_time(0.5));
}

TEST(Endurance, ManenicaIsNeverClamped) {
  const EnduranceCurve manenica;
  // Overloads keep shortening the hold (no floor), and T = 0 is the finite 892.8 s.
  EXPECT_LT(max_holding_time(manenica, 1.5), max_holding_time(manenica, 1.0));
  EXPECT_NEAR(max_holding_time(manenica, 1.5), 60.0 * std::exp(2.70 - 0.0448 * 150.0), 1e-9);
  EXPECT_GT(max_holding_time(manenica, 0.0), max_holding_time(manenica, 0.05));
}

struct TableRow {
  EnduranceCurve curve;
  double et[5];  // s at 20, 30, 50, 80, 100 %
};

TEST(Endurance, ReproducesEnduranceTableWithinTwoPercent) {
  const double loads[5] = {0.2, 0.3, 0.5, 0.8, 1.0};
  const TableRow rows[] = {
      {{EnduranceCurveKind::Manenica, BodyRegion::General}, {364, 233, 95, 25, 10}},
      {{EnduranceCurveKind::Rohmert, BodyRegion::General}, {390, 152, 66, 23, 6.0}},
      {{EnduranceCurveKind::FreyLaw, BodyRegion::General}, {531, 238, 87, 34, 22}},
      {{EnduranceCurveKind::FreyLaw, BodyRegion::Elbow}, {630, 257, 83, 29, 18}},
      {{EnduranceCurveKind::FreyLaw, BodyRegion::Shoulder}, {283, 135, 53, 22, 15}},
  };
  for (const TableRow& row : rows) {
    for (int j = 0; j < 5; ++j) {
      const double mht = max_holding_time(row.curve, loads[j]);
      EXPECT_NEAR(mht, row.et[j], 0.02 * row.et[j])
          << to_string(row.curve.kind) << "/" << to_string(row.curve.region) << " at " << loads[j];
    }
  }
}

TEST(Endurance, ConsumedEnduranceFormTracksRohmert) {
  const EnduranceCurve ce{EnduranceCurveKind::RohmertConsumedEndurance, BodyRegion::General};
  // 1236.5 / (100 T - 15)^0.618 - 72.5: at 20 % it is 385 s (Rohmert's table: 390).
  EXPECT_NEAR(max_holding_time(ce, 0.2), 1236.5 / std::pow(5.0, 0.618) - 72.5, 1e-9);
  EXPECT_NEAR(max_holding_time(ce, 0.2), 390.0, 0.02 * 390.0);
  EXPECT_NEAR(max_holding_time(ce, 0.5), 1236.5 / std::pow(35.0, 0.618) - 72.5, 1e-9);
}

TEST(Endurance, AlternativeCurvesAreFlooredAtRohmertThreshold) {
  // The recovery evaluates mht(Tbar) with Tbar near 0: the diverging curves are taken at
  // their validity floor, where they give ~900 s like Manenica's 892.8 s at 0.
  const EnduranceCurve rohmert{EnduranceCurveKind::Rohmert, BodyRegion::General};
  const EnduranceCurve frey{EnduranceCurveKind::FreyLaw, BodyRegion::General};
  const EnduranceCurve ce{EnduranceCurveKind::RohmertConsumedEndurance, BodyRegion::General};
  EXPECT_DOUBLE_EQ(max_holding_time(rohmert, 0.0), rohmert_max_holding_time(0.15));
  EXPECT_DOUBLE_EQ(max_holding_time(rohmert, 0.05), rohmert_max_holding_time(0.15));
  EXPECT_DOUBLE_EQ(max_holding_time(frey, 0.0),
                   frey_law_max_holding_time(0.15, BodyRegion::General));
  EXPECT_NEAR(max_holding_time(rohmert, 0.0), 927.0, 2.0);
  EXPECT_NEAR(max_holding_time(frey, 0.0), 936.0, 3.0);
  EXPECT_TRUE(std::isfinite(max_holding_time(ce, 0.0)));
  EXPECT_NEAR(max_holding_time(ce, 0.0), 1236.5 - 72.5, 1e-9);  // floor 0.16: base 1
  // Above the floor the raw curves are used.
  EXPECT_DOUBLE_EQ(max_holding_time(rohmert, 0.4), rohmert_max_holding_time(0.4));
}

TEST(Endurance, RohmertFormsStayPositiveWhenOverloaded) {
  const EnduranceCurve rohmert{EnduranceCurveKind::Rohmert, BodyRegion::General};
  const EnduranceCurve ce{EnduranceCurveKind::RohmertConsumedEndurance, BodyRegion::General};
  EXPECT_LT(rohmert_max_holding_time(1.3), 0.0);  // why the ceiling exists
  EXPECT_DOUBLE_EQ(max_holding_time(rohmert, 1.3), max_holding_time(rohmert, 1.0));
  EXPECT_GT(max_holding_time(ce, 2.0), 0.0);
  const EnduranceCurve frey{EnduranceCurveKind::FreyLaw, BodyRegion::Knee};
  EXPECT_LT(max_holding_time(frey, 1.5), max_holding_time(frey, 1.0));
}

TEST(Endurance, FreyLawRegionsDiffer) {
  for (const char* name : {"general", "ankle", "trunk", "elbow", "hand", "knee", "shoulder"}) {
    const BodyRegion r = parse_body_region(name);
    EXPECT_EQ(to_string(r), name);
    const PowerModelCoefficients c = frey_law_coefficients(r);
    EXPECT_NEAR(frey_law_max_holding_time(1.0, r), c.b0, 1e-12);  // ET(100 %) = b0
  }
  EXPECT_EQ(parse_body_region("grip"), BodyRegion::Hand);
  EXPECT_NEAR(frey_law_coefficients(BodyRegion::Ankle).b1, -2.06, 1e-12);
}

TEST(Endurance, ParsesCurveNames) {
  EXPECT_EQ(parse_endurance_curve_kind("manenica"), EnduranceCurveKind::Manenica);
  EXPECT_EQ(parse_endurance_curve_kind("rohmert"), EnduranceCurveKind::Rohmert);
  EXPECT_EQ(parse_endurance_curve_kind("rohmert_ce"), EnduranceCurveKind::RohmertConsumedEndurance);
  EXPECT_EQ(parse_endurance_curve_kind("frey_law"), EnduranceCurveKind::FreyLaw);
  const EnduranceCurve c = parse_endurance_curve("frey_law", "shoulder");
  EXPECT_EQ(c.kind, EnduranceCurveKind::FreyLaw);
  EXPECT_EQ(c.region, BodyRegion::Shoulder);
}

TEST(Endurance, RejectsBadInput) {
  const EnduranceCurve manenica;
  EXPECT_THROW(max_holding_time(manenica, std::nan("")), Error);
  EXPECT_THROW(max_holding_time(manenica, INFINITY), Error);
  EXPECT_THROW(max_holding_time(manenica, -0.1), Error);
  try {
    parse_endurance_curve_kind("weibull");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("curve"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("weibull"), std::string::npos) << e.what();
  }
  try {
    parse_body_region("neck");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("region"), std::string::npos) << e.what();
  }
}

// Fuzz finding (fuzz_option_parsers): the Frey-Law power model underflowed to a holding
// time of 0 s at a huge normalized torque.
TEST(Endurance, FuzzFindingFreyLawHoldingTimeStaysPositiveAtHugeOverloads) {
  const EnduranceCurve c = parse_endurance_curve("frey_law", "general");
  for (double T : {1.0, 1e3, 1e6, 1e12, 1e300}) {
    EXPECT_GT(max_holding_time(c, T), 0.0) << T;
  }
  EXPECT_EQ(max_holding_time(c, 1e300), max_holding_time(c, 1e6));
}

}  // namespace
}  // namespace halfjoint
