#pragma once
// The strength table (MODEL.md section 3; shared/data/strength.md; docs/STRENGTH.md): one
// row per (action, sex) giving the 50th-percentile maximum voluntary isometric torque of a
// muscle group as a function of posture. The default table is native/data/strength_table.csv,
// compiled into the library; users may load their own CSV with the same columns.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "halfjoint/named_enum.hpp"

namespace halfjoint {

enum class Sex { Male, Female };
inline constexpr EnumName<Sex> kSexNames[] = {
    {"male", Sex::Male, "male population (reference subject 75 kg, 1.75 m)"},
    {"female", Sex::Female, "female population (reference subject 62 kg, 1.65 m)"},
};

// "male" / "female"; throws Error naming `what` for anything else.
Sex parse_sex(const std::string& text, const std::string& what);
const char* to_string(Sex sex);

// How a row turns posture features into torque (docs/STRENGTH.md gives the angle of each).
enum class StrengthCurve {
  Constant,         // p1 N m
  ChaffinShoulder,  // (p1 + p2 aE + p3 aS) p4, angles in degrees (Chaffin)
  Cosine,           // p1 max(cos(p3 (phi - p2)), p4), phi in degrees (Tsunoda fit)
  Anderson,         // c1 m g h max(cos(c2 (theta - c3)), floor), p1..p4 = c1, c2, c3, floor
  Ratio,            // p1 x base action at the same posture; p2 (optional) moves the peak
};

inline constexpr EnumName<StrengthCurve> kStrengthCurveNames[] = {
    {"constant", StrengthCurve::Constant, "p1 N m"},
    {"chaffin_shoulder", StrengthCurve::ChaffinShoulder, "(p1 + p2 aE + p3 aS) p4 (Chaffin)"},
    {"cosine", StrengthCurve::Cosine, "p1 max(cos(p3 (phi - p2)), p4) (Tsunoda fit)"},
    {"anderson", StrengthCurve::Anderson, "c1 m g h max(cos(c2 (theta - c3)), floor)"},
    {"ratio", StrengthCurve::Ratio, "p1 x the base action at the same posture"},
};

StrengthCurve parse_curve(const std::string& text, const std::string& what);
const char* to_string(StrengthCurve curve);

struct StrengthRow {
  std::string action;
  Sex sex = Sex::Male;
  StrengthCurve curve = StrengthCurve::Constant;
  std::string base;  // Ratio only: the action this row is a multiple of
  // Parameters p1..p4; NaN where the CSV cell is empty.
  std::array<double, 4> p{};
  std::string source;  // citation, or where an assumed value's proportion came from
  bool assumed = false;
  // Columns the parser does not interpret (e.g. `evidence`), in header order.
  std::vector<std::pair<std::string, std::string>> extra;
  int line = 0;  // 1-based line in the CSV, for error messages
};

class StrengthTable {
 public:
  // Parses CSV text. `origin` names the text in errors ("file.csv", "built-in table").
  // Lines starting with '#' and blank lines are skipped; the first other line is the
  // header: columns action, sex, model, p1..p4, source, assumed are required, base is
  // optional (needed by ratio rows), anything else is kept as text. Fields may be quoted
  // ("a, b" with "" for a quote). Throws Error "strength table '<origin>', line L, column C
  // (<name>): ..." for: unknown sex or model, bad or non-finite number, assumed not 0/1,
  // duplicate (action, sex), parameters invalid for the model (constant <= 0, non-positive
  // peaks or factors, floors outside (0, 1], a Chaffin strength <= 0 somewhere on
  // [0, 180] x [0, 180]), a ratio base that is missing for that sex, a cycle of ratios, a
  // moved peak on a base without one; and when `generic` lacks a row for either sex.
  static StrengthTable parse(const std::string& text, const std::string& origin);
  // Reads and parses a file; errors name the path.
  static StrengthTable from_file(const std::string& path);
  // The compiled-in native/data/strength_table.csv (parsed once).
  static const StrengthTable& builtin();

  const std::vector<StrengthRow>& rows() const { return rows_; }
  const std::vector<std::string>& columns() const { return columns_; }
  const std::string& origin() const { return origin_; }
  // Row index for (action, sex), or -1.
  int find(const std::string& action, Sex sex) const;
  bool has_action(const std::string& action) const;
  // Distinct action names in table order.
  std::vector<std::string> actions() const;

 private:
  std::vector<StrengthRow> rows_;
  std::vector<std::string> columns_;
  std::string origin_;
};

}  // namespace halfjoint
