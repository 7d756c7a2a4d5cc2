// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Threads for the leave-one-out folds of one hand-eye model choice (internal; batch sets it
// when it has fewer datasets than workers).

namespace spherecal::detail {

/// solveHandEyeModels runs its folds on this many threads (process-wide, default 1). The
/// figures do not depend on it: each fold writes its own slot and the means are summed in
/// fold order afterwards.
void setFoldThreads(unsigned threads);
unsigned foldThreads();

}  // namespace spherecal::detail
