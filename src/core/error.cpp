#include "handrig/core/error.h"

namespace handrig {

void FailCheck(const char* condition, const char* file, int line, const std::string& msg) {
  std::string text = std::string("internal error: check failed: ") + condition + " at " + file +
                     ":" + std::to_string(line);
  if (!msg.empty()) text += ": " + msg;
  throw InternalError(text);
}

}  // namespace handrig
