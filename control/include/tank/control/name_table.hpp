// One table per enumeration: row i names the enum's value i. The table is the
// one source of the value's name (and of what else the row says), so that
// to_string, the parse from a name, and every artifact another language reads
// (tank-names: config/names.json, hil/scripts/tank_names.py, the completion's
// word lists) cannot disagree.
//
// A row is any struct with `value` (the enumerator) and `name` (a string
// literal, so name.data() is NUL-terminated). The helpers are constexpr and
// allocate nothing: the RT loop may call them.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace tank::control {

// Each row sits at its value's index, and the names are unique snake_case
// words (the checks a table's static_assert makes).
template <class Row, std::size_t N>
constexpr bool rows_in_enum_order(const Row (&rows)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    if (static_cast<std::size_t>(rows[i].value) != i) return false;
  }
  return true;
}

template <class Row, std::size_t N>
constexpr bool names_are_unique_snake_case(const Row (&rows)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    const std::string_view n = rows[i].name;
    if (n.empty() || n.front() < 'a' || n.front() > 'z') return false;
    for (char c : n) {
      if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (rows[j].name == n) return false;
    }
  }
  return true;
}

template <class Row, std::size_t N>
constexpr bool valid_name_table(const Row (&rows)[N]) noexcept {
  return rows_in_enum_order(rows) && names_are_unique_snake_case(rows);
}

// The row of `v` (the first row for a value outside the enum).
template <class Row, std::size_t N, class E>
constexpr const Row& row_of(const Row (&rows)[N], E v) noexcept {
  const auto i = static_cast<std::size_t>(v);
  return rows[i < N ? i : 0];
}

// The name of `v`; "unknown" for a value outside the enum.
template <class Row, std::size_t N, class E>
constexpr const char* name_of(const Row (&rows)[N], E v) noexcept {
  const auto i = static_cast<std::size_t>(v);
  return i < N ? rows[i].name.data() : "unknown";
}

// The value named `name`, or nullopt.
template <class Row, std::size_t N>
constexpr std::optional<decltype(Row::value)> value_named(const Row (&rows)[N], std::string_view name) noexcept {
  for (const Row& r : rows) {
    if (r.name == name) return r.value;
  }
  return std::nullopt;
}

// The names alone, in the enum's order (for a std::span<const std::string_view>).
template <class Row, std::size_t N>
constexpr std::array<std::string_view, N> names_of(const Row (&rows)[N]) noexcept {
  std::array<std::string_view, N> a{};
  for (std::size_t i = 0; i < N; ++i) a[i] = rows[i].name;
  return a;
}

}  // namespace tank::control
