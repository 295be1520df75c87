// Every named enum (named_enum.hpp tables) reads back its own name, and a value outside the
// enum (a corrupt value: enum class holds any int) gets the defensive error or "unknown"
// instead of a wrong curve or name.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "halfjoint/endurance.hpp"
#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/static_torques.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// parse(to_string(v)) == v and to_string(v) is the first row's name of v (aliases after).
template <class E, std::size_t N, class Parse, class Name>
void expect_round_trip(const EnumName<E> (&table)[N], Parse parse, Name name) {
  for (const EnumName<E>& row : table) {
    EXPECT_EQ(parse(row.name), row.value) << row.name;
    const std::string first = enum_name(table, row.value);
    EXPECT_EQ(std::string(name(row.value)), first) << row.name;
  }
}

}  // namespace

TEST(EnumNames, EveryTableReadsBackItsNames) {
  expect_round_trip(kEnduranceCurveNames, parse_endurance_curve_kind,
                    [](EnduranceCurveKind k) { return to_string(k); });
  expect_round_trip(kBodyRegionNames, parse_body_region, [](BodyRegion r) { return to_string(r); });
  expect_round_trip(kFactorModeNames, parse_factor_mode, [](FactorMode m) { return to_string(m); });
  expect_round_trip(kIntegratorNames, parse_integrator, [](Integrator i) { return to_string(i); });
  expect_round_trip(kFatigueModelNames, parse_fatigue_model,
                    [](FatigueModelKind m) { return to_string(m); });
  expect_round_trip(kGuardActivationNames, parse_guard_activation,
                    [](GuardActivation a) { return to_string(a); });
  EXPECT_EQ(to_string(BodyRegion::Hand), "hand");  // "grip" is its alias
  EXPECT_EQ(to_string(EnduranceCurveKind::RohmertConsumedEndurance), "rohmert_ce");
  for (const SupportSplitEntry& e : kSupportSplits) {
    EXPECT_EQ(parse_support_split(e.name), e.value);
    EXPECT_STREQ(support_split_name(e.value), e.name);
  }
  EXPECT_EQ(error_of([] { parse_guard_activation("always"); }),
            "guard_activation: unknown value 'always' (expected 'inequality' or 'raise')");
}

TEST(EnumNames, ACorruptValueIsRefusedNotReadAsAnother) {
  const auto region = static_cast<BodyRegion>(99);
  const auto kind = static_cast<EnduranceCurveKind>(99);
  EXPECT_EQ(error_of([&] { frey_law_coefficients(region); }),
            "frey_law_coefficients: unknown body region");
  EXPECT_EQ(error_of([&] { endurance_validity(kind); }), "endurance_validity: unknown curve kind");
  // The validity check runs first on the checked path.
  EXPECT_EQ(error_of([&] {
              max_holding_time_checked({kind, BodyRegion::General}, 0.5);
            }),
            "endurance_validity: unknown curve kind");
  EXPECT_EQ(error_of([] { support_split_name(static_cast<SupportSplit>(7)); }),
            "support_split: unknown value 7");
  EXPECT_EQ(to_string(kind), "unknown");
  EXPECT_EQ(to_string(static_cast<FactorMode>(5)), "unknown");
}

// The checked path of the paper's curve (the inline fast path skips it): eq. (1),
// MHT = 60 exp(2.70 - 4.48 T) s with T as a fraction, over the whole real line (MODEL.md:
// never clamped), the same number as the fast path.
TEST(EnumNames, ManenicaOnTheCheckedPathIsEquationOne) {
  const EnduranceCurve manenica{EnduranceCurveKind::Manenica, BodyRegion::General};
  const EnduranceValidity v = endurance_validity(EnduranceCurveKind::Manenica);
  EXPECT_TRUE(std::isinf(v.lower) && v.lower < 0);
  EXPECT_TRUE(std::isinf(v.upper) && v.upper > 0);
  for (double T : {0.0, 0.15, 0.5, 1.0, 2.5}) {
    EXPECT_NEAR(max_holding_time_checked(manenica, T), 60.0 * std::exp(2.70 - 4.48 * T),
                1e-12 * 60.0 * std::exp(2.70))
        << T;
    EXPECT_EQ(max_holding_time_checked(manenica, T), max_holding_time(manenica, T)) << T;
  }
  EXPECT_NEAR(max_holding_time_checked(manenica, 0.5), 95.0444, 1e-3);  // 60 e^0.46 s
}
