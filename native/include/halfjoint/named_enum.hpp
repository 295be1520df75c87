#pragma once
// One table per enum: {name, value, doc}. The table is the single source of an enum's
// names; parsing, to_string, the error text that lists the accepted names and the
// Python module's option listing (halfjoint.options()) all read it. An alias is a second
// row with the same value: parsing accepts it, to_string gives the first row's name.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "halfjoint/errors.hpp"

namespace halfjoint {

template <class E>
struct EnumName {
  const char* name;
  E value;
  const char* doc;
};

// "'a', 'b' or 'c'": the accepted names of a table, for error messages.
template <class E, std::size_t N>
std::string enum_choices(const EnumName<E> (&table)[N]) {
  std::string s;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) s += i + 1 == N ? " or " : ", ";
    s += std::string("'") + table[i].name + "'";
  }
  return s;
}

// The value named `name`; otherwise Error "<what>: unknown <noun> '<name>' (expected ...)".
template <class E, std::size_t N>
E parse_enum(const EnumName<E> (&table)[N], const std::string& name, const std::string& what,
             const char* noun) {
  for (const EnumName<E>& row : table) {
    if (name == row.name) return row.value;
  }
  throw Error(what + ": unknown " + noun + " '" + name + "' (expected " + enum_choices(table) +
              ")");
}

// The first name of `value`; "unknown" for a value the table lacks (a corrupt value).
template <class E, std::size_t N>
const char* enum_name(const EnumName<E> (&table)[N], E value) {
  for (const EnumName<E>& row : table) {
    if (row.value == value) return row.name;
  }
  return "unknown";
}

// (name, doc) of every row, aliases included, in table order: the module's listing.
template <class E, std::size_t N>
std::vector<std::pair<std::string, std::string>> enum_listing(const EnumName<E> (&table)[N]) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const EnumName<E>& row : table) out.emplace_back(row.name, row.doc);
  return out;
}

}  // namespace halfjoint
