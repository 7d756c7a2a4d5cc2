// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// One index loop on several threads, for work whose items are independent and write only
// their own slot (the batch report's pages, the report's profile refits).
#include <cstddef>
#include <functional>

namespace spherecal {

/// Threads for `count` items when asked for `jobs` (0: one per hardware thread): at most
/// `count`, at least 1.
unsigned parallelThreads(unsigned jobs, std::size_t count);

/// Calls body(i) for every i in [0, count) on `threads` threads, the calling one among them,
/// each taking the next index. An exception is rethrown for the lowest index, as the serial
/// loop would have thrown first; a thread that cannot start leaves its indices to the others.
void parallelFor(std::size_t count, unsigned threads, const std::function<void(std::size_t)>& body);

}  // namespace spherecal
