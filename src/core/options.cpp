#include "handrig/core/options.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace handrig {

bool ParseBool(std::string_view s, bool* out) {
  if (s == "true" || s == "1" || s == "yes" || s == "on") return *out = true, true;
  if (s == "false" || s == "0" || s == "no" || s == "off") return *out = false, true;
  return false;
}

bool ParseInt(std::string_view s, int* out) {
  int value = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return false;
  *out = value;
  return true;
}

bool ParseDouble(std::string_view s, double* out) {
  std::string text(s);
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

std::string FormatDouble(double value) {
  char buf[64];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

void ThrowBadValue(std::string_view name, std::string_view text, std::string_view type) {
  throw InputError("option " + std::string(name) + ": cannot read '" + std::string(text) + "'",
                   "expected a value of type " + std::string(type));
}

std::string CanonicalText(const std::vector<Field>& fields) {
  std::string out;
  for (const Field& f : fields) out += f.name + "=" + f.get() + "\n";
  return out;
}

void Require(bool condition, std::string_view option, std::string_view requirement) {
  if (condition) return;
  throw InputError("option " + std::string(option) + " is out of range",
                   std::string(option) + " must be " + std::string(requirement),
                   "fix it in the config file or with --set");
}

}  // namespace handrig
