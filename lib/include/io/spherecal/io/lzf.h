// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file LZF, the block compression of PCD's binary_compressed bodies.
///
/// The encoder makes the same choices as PCL 1.13's `pcl::lzfCompress` (a 2^13-entry hash
/// of 3-byte prefixes, back references up to 8 KiB back and 264 bytes long), so a file
/// written here is byte for byte the one PCL writes; test `Lzf.MatchesPcl` pins that. It
/// lives here so that the spherecal executable does not load libpcl_io (and, through it,
/// VTK) to read or write a profile.
#include <cstddef>

namespace spherecal::detail {

/// Compress `in_len` bytes into `out` (room for `out_len`). Returns the compressed size,
/// or 0 when it does not fit in `out_len` or either length is 0 (as PCL's).
unsigned lzfCompress(const void* in, unsigned in_len, void* out, unsigned out_len);

/// Decompress one block. Returns the number of bytes written to `out`, or 0 when the block
/// is corrupt or would overflow `out_len` (as PCL's). Never reads or writes outside the
/// two buffers.
unsigned lzfDecompress(const void* in, unsigned in_len, void* out, unsigned out_len);

}  // namespace spherecal::detail
