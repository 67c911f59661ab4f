#pragma once
// Ceres (the global mapper, the joints' refinement) logs through Google's glog, which would print
// its warnings ("Linear solver failure ...") on the terminal and may leave log files in /tmp.
// RouteGlogToSpdlog() sends all of it to the one logger at debug level (the stage's log file)
// and writes no glog files. Call once, before any stage runs.
namespace handrig {
void RouteGlogToSpdlog(const char* program);
}
