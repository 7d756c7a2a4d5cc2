// SPDX-License-Identifier: BSD-3-Clause
// LZF (the format of Marc Lehmann's liblzf, as PCD's binary_compressed uses it). The stream
// is a sequence of runs:
//   000LLLLL + L+1 bytes            literal run of 1..32 bytes
//   LLLooooo oooooooo               back reference, length L+2 (3..8), offset o+1 (1..8192)
//   111ooooo LLLLLLLL oooooooo      back reference, length L+9 (9..264), offset o+1
#include "spherecal/io/lzf.h"

#include <cstdint>
#include <cstring>
#include <vector>

namespace spherecal::detail {
namespace {

constexpr unsigned kHashBits = 13;  // HLOG of the lzf.cpp in Debian's libpcl-io 1.13: it decides the output
constexpr unsigned kHashSize = 1u << kHashBits;
constexpr std::size_t kMaxLiteral = 32;
constexpr std::size_t kMaxOffset = 1u << 13;
constexpr std::size_t kMaxMatch = 264;  // (1 << 8) + (1 << 3)

/// Slot of the 3 bytes in the low 24 bits of `h` (a multiplicative-like hash; the encoder
/// must use the same one as PCL's for identical output).
inline unsigned slotOf(std::uint32_t h) {
  return ((h >> (24 - kHashBits)) - h) & (kHashSize - 1);
}

}  // namespace

unsigned lzfCompress(const void* in, unsigned in_len, void* out, unsigned out_len) {
  if (in_len == 0 || out_len == 0) return 0;
  const auto* const src = static_cast<const unsigned char*>(in);
  auto* const dst = static_cast<unsigned char*>(out);
  // Positions are stored +0: a slot holding 0 means "empty", so a match starting at the
  // first byte is never taken (as in PCL's encoder).
  std::vector<std::uint32_t> table(kHashSize, 0);

  std::size_t ip = 0;           // next input byte
  std::size_t op = 1;           // next output byte; dst[run_start] is the open run's control
  std::size_t literals = 0;     // bytes in the open literal run
  const std::size_t n = in_len;
  const std::size_t cap = out_len;
  const auto closeRun = [&] { dst[op - literals - 1] = static_cast<unsigned char>(literals - 1); };

  if (n >= 3) {
    std::uint32_t h = (std::uint32_t{src[0]} << 8) | src[1];
    while (ip + 2 < n) {
      h = (h << 8) | src[ip + 2];
      std::uint32_t& slot = table[slotOf(h)];
      const std::size_t ref = slot;
      slot = static_cast<std::uint32_t>(ip);
      const bool match = ref < ip && ip - ref - 1 < kMaxOffset && ref > 0 &&
                         src[ref] == src[ip] && src[ref + 1] == src[ip + 1] && src[ref + 2] == src[ip + 2];
      if (!match) {
        if (op >= cap) return 0;
        dst[op++] = src[ip++];
        if (++literals == kMaxLiteral) {
          closeRun();
          literals = 0;
          ++op;
        }
        continue;
      }
      const std::size_t offset = ip - ref - 1;
      std::size_t max_len = n - ip - 2;
      if (max_len > kMaxMatch) max_len = kMaxMatch;
      if (op + 4 >= cap && op - (literals == 0 ? 1 : 0) + 4 >= cap) return 0;
      // Close the literal run (or take back its unused control byte).
      closeRun();
      if (literals == 0) --op;
      // Matched bytes (the first three are equal). As liblzf's encoder, a long candidate is
      // first compared over bytes 3..18 whatever max_len says (it can end up to 2 bytes past
      // it, still inside the input): identical output needs the same lengths.
      std::size_t len = 2;
      bool ended = false;
      if (max_len > 16) {
        for (int k = 0; k < 16 && !ended; ++k) {
          ++len;
          ended = src[ref + len] != src[ip + len];
        }
      }
      if (!ended) {
        do ++len;
        while (len < max_len && src[ref + len] == src[ip + len]);
      }
      const std::size_t code = len - 2;
      if (code < 7) {
        dst[op++] = static_cast<unsigned char>((offset >> 8) + (code << 5));
      } else {
        dst[op++] = static_cast<unsigned char>((offset >> 8) + (7u << 5));
        dst[op++] = static_cast<unsigned char>(code - 7);
      }
      dst[op++] = static_cast<unsigned char>(offset);
      literals = 0;
      ++op;  // the next run's control byte
      ip += len;
      if (ip + 2 >= n) break;
      // Hash the last byte of the match with the next two, then go on after it.
      h = (std::uint32_t{src[ip - 1]} << 16) | (std::uint32_t{src[ip]} << 8) | src[ip + 1];
      table[slotOf(h)] = static_cast<std::uint32_t>(ip - 1);
    }
  }
  if (op + 3 > cap) return 0;
  for (; ip < n; ++ip) {
    if (op >= cap) return 0;
    dst[op++] = src[ip];
    if (++literals == kMaxLiteral) {
      closeRun();
      literals = 0;
      ++op;
    }
  }
  closeRun();
  if (literals == 0) --op;
  return static_cast<unsigned>(op);
}

unsigned lzfDecompress(const void* in, unsigned in_len, void* out, unsigned out_len) {
  const auto* const src = static_cast<const unsigned char*>(in);
  auto* const dst = static_cast<unsigned char*>(out);
  std::size_t ip = 0, op = 0;
  if (in_len == 0) return 0;
  while (ip < in_len) {
    const unsigned ctrl = src[ip++];
    if (ctrl < kMaxLiteral) {
      const std::size_t len = ctrl + 1;
      if (op + len > out_len || ip + len > in_len) return 0;
      std::memcpy(dst + op, src + ip, len);
      op += len;
      ip += len;
      continue;
    }
    std::size_t len = ctrl >> 5;
    if (ip >= in_len) return 0;
    if (len == 7) {
      len += src[ip++];
      if (ip >= in_len) return 0;
    }
    const std::size_t back = ((std::size_t{ctrl} & 0x1f) << 8) + src[ip++] + 1;
    len += 2;
    if (op + len > out_len || back > op) return 0;
    // Byte by byte: the source may overlap what is being written (a run).
    const unsigned char* from = dst + op - back;
    for (std::size_t k = 0; k < len; ++k) dst[op + k] = from[k];
    op += len;
  }
  return static_cast<unsigned>(op);
}

}  // namespace spherecal::detail
