// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

#include "spherecal/error.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

std::string kindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string sizeText(std::uintmax_t bytes) {
  if (bytes >= (1u << 20) && bytes % (1u << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " byte";
}

}  // namespace

std::string readInputFile(const fs::path& path, const std::string& what, std::uintmax_t max_bytes,
                          InputText text) {
  const std::string shown = path.string();
  if (shown.find('\0') != std::string::npos)  // the OS would see the name cut at the NUL
    throw InvalidInput(quoteInput(shown) + ": NUL byte in the " + what + "'s file name");
  // open, fstat, read, close: one descriptor for the checks and the bytes (a batch reads
  // 30 scans per dataset: stat, stat and a stream's set-up per file were measurable). O_NONBLOCK:
  // opening a FIFO must not wait for a writer before fstat refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT || err == ENOTDIR) throw IoError(shown + ": " + what + " not found");
    if (err == EACCES || err == EPERM) throw IoError(shown + ": cannot open " + what + ": " + std::strerror(err));
    throw IoError(shown + ": cannot read " + what + ": " + std::strerror(err));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw IoError(shown + ": cannot read " + what + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw IoError(shown + ": cannot read " + what + ": " + kindOf(st.st_mode) + ", expected a regular file");
  const auto size = static_cast<std::uintmax_t>(st.st_size);
  if (size > max_bytes)
    throw InvalidInput(shown + ": " + what + " of " + std::to_string(size) + " bytes, larger than the " +
                       sizeText(max_bytes) + " limit (docs/formats.md, \"Limits\")");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t r = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw IoError(shown + ": cannot read " + what + ": " + std::strerror(errno));
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  if (got != bytes.size()) throw IoError(shown + ": cannot read " + what + " (changed while being read?)");
  if (text == InputText::Yes) rejectNul(bytes, shown, what);
  return bytes;
}

void rejectNul(std::string_view text, const std::string& shown, const std::string& what) {
  const std::size_t at = text.find('\0');
  if (at == std::string_view::npos) return;
  const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
  throw InvalidInput(shown + ":" + std::to_string(line) + ": NUL byte in " + what +
                     " (a text file holds none)");
}

bool checkedMultiply(std::size_t a, std::size_t b, std::size_t& out) {
  if (a != 0 && b > std::numeric_limits<std::size_t>::max() / a) return false;
  out = a * b;
  return true;
}

bool checkedAdd(std::size_t a, std::size_t b, std::size_t& out) {
  if (b > std::numeric_limits<std::size_t>::max() - a) return false;
  out = a + b;
  return true;
}

}  // namespace spherecal
