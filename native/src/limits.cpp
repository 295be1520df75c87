// The range check shared by every input and option (limits.hpp).
#include "halfjoint/limits.hpp"

#include <cmath>

namespace halfjoint {

std::string Range::text() const {
  if (std::isinf(upper)) {
    return std::string("finite and ") + (lower_closed ? ">= " : "> ") + format_number(lower);
  }
  if (std::isinf(lower)) {
    return std::string("finite and ") + (upper_closed ? "<= " : "< ") + format_number(upper);
  }
  return std::string("in ") + (lower_closed ? "[" : "(") + format_number(lower) + ", " +
         format_number(upper) + (upper_closed ? "]" : ")");
}

void require_range(double value, const Range& range, const std::string& what) {
  if (!range.contains(value)) {
    throw Error(what + " must be " + range.text() + ", got " + format_number(value));
  }
}

}  // namespace halfjoint
