#pragma once
// Errors. Bad input, bad options and data failures throw handrig::Error, which carries what went
// wrong, why, and a hint for the user; the driver prints all three and exits 2 or 3.
// Programmer errors (broken invariants) use HR_CHECK, which throws InternalError with file:line.
#include <stdexcept>
#include <string>

namespace handrig {

class Error : public std::runtime_error {
 public:
  Error(std::string what, std::string why = {}, std::string hint = {})
      : std::runtime_error(std::move(what)), why_(std::move(why)), hint_(std::move(hint)) {}
  const std::string& why() const { return why_; }
  const std::string& hint() const { return hint_; }

 private:
  std::string why_;
  std::string hint_;
};

// Input the user gave is unusable (driver exit code 2) rather than a stage failing on its data (3).
class InputError : public Error {
 public:
  using Error::Error;
};

class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void FailCheck(const char* condition, const char* file, int line, const std::string& msg);

}  // namespace handrig

#define HR_CHECK(cond, ...)                                                           \
  do {                                                                                \
    if (!(cond)) ::handrig::FailCheck(#cond, __FILE__, __LINE__, std::string{__VA_ARGS__}); \
  } while (0)
