// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/input_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>

#include "spherecal/error.h"

namespace spherecal {
namespace {

namespace fs = std::filesystem;

std::string kindOf(fs::file_type type) {
  switch (type) {
    case fs::file_type::directory: return "a directory";
    case fs::file_type::fifo: return "a FIFO (named pipe)";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::socket: return "a socket";
    default: return "not a regular file";
  }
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
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);  // follows symbolic links
  if (st.type() == fs::file_type::not_found) throw IoError(shown + ": " + what + " not found");
  if (ec) throw IoError(shown + ": cannot read " + what + ": " + ec.message());
  if (st.type() != fs::file_type::regular)
    throw IoError(shown + ": cannot read " + what + ": " + kindOf(st.type()) +
                  ", expected a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError(shown + ": cannot read " + what + ": " + ec.message());
  if (size > max_bytes)
    throw InvalidInput(shown + ": " + what + " of " + std::to_string(size) + " bytes, larger than the " +
                       sizeText(max_bytes) + " limit (docs/formats.md, \"Limits\")");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(shown + ": cannot open " + what + ": " + std::strerror(errno));
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (in.bad() || static_cast<std::size_t>(in.gcount()) != bytes.size())
    throw IoError(shown + ": cannot read " + what + " (changed while being read?)");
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
