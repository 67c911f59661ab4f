#pragma once
// Options. Every options struct lists its fields once, in `void Describe(Fields&)`:
//
//   struct IngestOptions {
//     int max_image_size = 3200;  // longest side after downscaling, px
//     void Describe(Fields& f) { f("max_image_size", max_image_size, "longest side, px"); }
//     void Check() const;  // throws handrig::InputError naming the bad option
//   };
//
// That one listing serves YAML loading, `--set key=value`, fingerprint hashing and the dump of the
// effective config. Enums are described by specialising EnumNames<E>.
#include <array>
#include <functional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "handrig/core/error.h"

namespace handrig {

// Specialise for each enum used as an option: static constexpr std::array<std::pair<E, const char*>, N>
// kNames = {...};
template <class E>
struct EnumNames;

template <class E>
std::string EnumToString(E value) {
  for (const auto& [v, name] : EnumNames<E>::kNames)
    if (v == value) return name;
  HR_CHECK(false, "enum value without a name");
}

template <class E>
std::string EnumChoices() {
  std::string out;
  for (const auto& [v, name] : EnumNames<E>::kNames) out += (out.empty() ? "" : "|") + std::string(name);
  return out;
}

template <class E>
bool EnumFromString(std::string_view text, E* value) {
  for (const auto& [v, name] : EnumNames<E>::kNames)
    if (text == name) {
      *value = v;
      return true;
    }
  return false;
}

// One option field seen as text.
struct Field {
  std::string name;
  std::string doc;
  std::string type;  // "bool", "int", "float", "string", or "a|b|c" for enums
  std::function<std::string()> get;
  std::function<void(std::string_view)> set;  // throws InputError on a malformed value
};

bool ParseBool(std::string_view text, bool* out);
bool ParseInt(std::string_view text, int* out);
bool ParseDouble(std::string_view text, double* out);
std::string FormatDouble(double value);  // shortest text that reads back exactly

[[noreturn]] void ThrowBadValue(std::string_view name, std::string_view text, std::string_view type);

class Fields {
 public:
  template <class T>
  void operator()(std::string name, T& value, std::string doc) {
    Field f{std::move(name), std::move(doc), {}, {}, {}};
    const std::string n = f.name;
    if constexpr (std::is_same_v<T, bool>) {
      f.type = "bool";
      f.get = [&value] { return std::string(value ? "true" : "false"); };
      f.set = [&value, n](std::string_view s) { if (!ParseBool(s, &value)) ThrowBadValue(n, s, "bool"); };
    } else if constexpr (std::is_same_v<T, int>) {
      f.type = "int";
      f.get = [&value] { return std::to_string(value); };
      f.set = [&value, n](std::string_view s) { if (!ParseInt(s, &value)) ThrowBadValue(n, s, "int"); };
    } else if constexpr (std::is_same_v<T, double>) {
      f.type = "float";
      f.get = [&value] { return FormatDouble(value); };
      f.set = [&value, n](std::string_view s) { if (!ParseDouble(s, &value)) ThrowBadValue(n, s, "float"); };
    } else if constexpr (std::is_same_v<T, std::string>) {
      f.type = "string";
      f.get = [&value] { return value; };
      f.set = [&value](std::string_view s) { value = std::string(s); };
    } else if constexpr (std::is_enum_v<T>) {
      f.type = EnumChoices<T>();
      f.get = [&value] { return EnumToString(value); };
      f.set = [&value, n](std::string_view s) {
        if (!EnumFromString(s, &value)) ThrowBadValue(n, s, EnumChoices<T>());
      };
    } else {
      static_assert(sizeof(T) == 0, "unsupported option type");
    }
    fields_.push_back(std::move(f));
  }

  const std::vector<Field>& list() const { return fields_; }

 private:
  std::vector<Field> fields_;
};

// The fields of an options struct, bound to that struct (valid while it lives).
template <class Options>
std::vector<Field> FieldsOf(Options& options) {
  Fields f;
  options.Describe(f);
  return f.list();
}

// "name=value\n" for every field, in listing order: the text that fingerprints hash.
std::string CanonicalText(const std::vector<Field>& fields);

// Throws InputError when `condition` is false: "option <name> ...".
void Require(bool condition, std::string_view option, std::string_view requirement);

}  // namespace handrig
