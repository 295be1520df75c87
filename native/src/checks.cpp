// The shared input checks (checks.hpp).
#include "halfjoint/checks.hpp"

#include <cmath>
#include <sstream>

namespace halfjoint {

namespace {

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::string Range::text() const {
  if (std::isinf(upper))
    return std::string("finite and ") + (lower_closed ? ">= " : "> ") + number(lower);
  if (std::isinf(lower))
    return std::string("finite and ") + (upper_closed ? "<= " : "< ") + number(upper);
  return std::string("in ") + (lower_closed ? "[" : "(") + number(lower) + ", " + number(upper) +
         (upper_closed ? "]" : ")");
}

void require_range(double value, const Range& range, const std::string& what) {
  if (!range.contains(value)) {
    throw Error(what + " must be " + range.text() + ", got " + std::to_string(value));
  }
}


}  // namespace halfjoint
