#pragma once
// Thread count for the whole program (--threads) and a simple parallel loop.
#include <functional>

namespace handrig {

void SetNumThreads(int n);  // n <= 0: all hardware threads
int NumThreads();

// Calls fn(i) for i in [begin, end) on NumThreads() threads, in chunks. Exceptions thrown by fn
// are rethrown (the first one) after all threads finished.
void ParallelFor(int begin, int end, const std::function<void(int)>& fn);

}  // namespace handrig
