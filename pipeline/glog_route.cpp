#include "pipeline/glog_route.h"

#include <glog/logging.h>
#include <spdlog/spdlog.h>

#include <string>

namespace handrig {
namespace {

class SpdlogSink : public google::LogSink {
 public:
  using google::LogSink::send;
  void send(google::LogSeverity severity, const char* /*full_filename*/, const char* base_filename,
            int line, const google::LogMessageTime& /*time*/, const char* message,
            size_t message_len) override {
    spdlog::debug("glog {} {}:{}: {}", google::GetLogSeverityName(severity), base_filename, line,
                  std::string(message, message_len));
  }
};

}  // namespace

void RouteGlogToSpdlog(const char* program) {
  static SpdlogSink sink;
  if (google::IsGoogleLoggingInitialized()) return;
  google::InitGoogleLogging(program);
  for (int severity = 0; severity < google::NUM_SEVERITIES; ++severity)
    google::SetLogDestination(severity, "");  // no log files
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  google::AddLogSink(&sink);
}

}  // namespace handrig
