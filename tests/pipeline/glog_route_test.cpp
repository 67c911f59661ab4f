// glog (Ceres' logger) goes to the one logger, not to the terminal.
#include "pipeline/glog_route.h"

#include <glog/logging.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

namespace handrig {
namespace {

TEST(RouteGlogToSpdlog, WarningsReachTheLogNotTheTerminal) {
  auto ring = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(16);
  auto previous = spdlog::default_logger();
  auto logger = std::make_shared<spdlog::logger>("test", ring);
  logger->set_level(spdlog::level::debug);
  spdlog::set_default_logger(logger);
  RouteGlogToSpdlog("glog_route_test");
  testing::internal::CaptureStderr();
  LOG(WARNING) << "Linear solver failure (test)";
  LOG(ERROR) << "an error (test)";
  const std::string terminal = testing::internal::GetCapturedStderr();
  spdlog::set_default_logger(previous);
  EXPECT_EQ(terminal, "");
  const std::vector<std::string> lines = ring->last_formatted();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("glog WARNING"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("Linear solver failure (test)"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("glog ERROR"), std::string::npos) << lines[1];
}

}  // namespace
}  // namespace handrig
