// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <system_error>

#include "spherecal/error.h"
#include "spherecal/text.h"

namespace spherecal {
namespace {

void syncFile(const std::filesystem::path& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError(path.string() + ": cannot reopen to sync: " + std::strerror(errno));
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw IoError(path.string() + ": fsync failed: " + std::strerror(errno));
}

}  // namespace

void requireReplaceableFile(const std::filesystem::path& path) {
  // The rename would put a file where a device, FIFO, socket or folder was (-o /dev/null
  // replaced the device node when run as root): only a regular file (or a link to one) is replaced.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw IoError(path.string() + ": not a regular file (" +
                  (S_ISDIR(st.st_mode) ? "a folder" : S_ISFIFO(st.st_mode) ? "a FIFO"
                   : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device" : "a socket or special file") +
                  "), not replaced: give the path of a file to write");
}

void refuseInputAsOutput(const std::string& option, const std::string& output, const NamedInputs& inputs) {
  if (output.empty()) return;
  for (const auto& [what, path] : inputs) {
    std::error_code ec;
    if (!path.empty() && std::filesystem::equivalent(output, path, ec) && !ec)
      throw InvalidInput(option + " " + output + ": is " + what + " (" + path.string() +
                         "), an input of this command: give another path (nothing was written)");
  }
}

std::filesystem::path temporaryBeside(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  // Hidden, unique per process and call; a leftover (after SIGKILL) is never mistaken for a
  // result because it does not carry the final name.
  return path.parent_path() / (temporaryPrefix(path) + std::to_string(::getpid()) + "." + std::to_string(counter++));
}

std::string temporaryPrefix(const std::filesystem::path& path) {
  constexpr std::size_t kNameMax = 255, kSuffixMax = 21;  // "PID.N": 10 digits, '.', 10 digits
  const std::string name = path.filename().string();
  std::string prefix = "." + name + ".tmp.";
  if (prefix.size() + kSuffixMax <= kNameMax) return prefix;
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(fnv1a64(name)));
  const std::size_t keep = kNameMax - kSuffixMax - (1 + 1 + 16 + 5);  // '.', '~', hash, ".tmp."
  return "." + name.substr(0, keep) + "~" + hash + ".tmp.";
}

void replaceFileAtomic(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path&)>& write) {
  requireReplaceableFile(path);
  const std::filesystem::path tmp = temporaryBeside(path);
  try {
    write(tmp);
    syncFile(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw IoError(path.string() + ": cannot rename temporary file into place: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

void writeFileAtomic(const std::filesystem::path& path, const std::string& content) {
  replaceFileAtomic(path, [&](const std::filesystem::path& tmp) {
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(path.string() + ": cannot create file: " + std::strerror(errno));
    const char* p = content.data();
    std::size_t left = content.size();
    while (left > 0) {
      ssize_t n = ::write(fd, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        int err = errno;
        ::close(fd);
        throw IoError(path.string() + ": write failed: " + std::strerror(err));
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    if (::close(fd) != 0) throw IoError(path.string() + ": close failed: " + std::strerror(errno));
  });
}

std::filesystem::path makeTemporaryFolderBeside(const std::filesystem::path& target, const std::string& tag) {
  const std::filesystem::path abs = std::filesystem::absolute(target);
  std::string tmpl = (abs.parent_path() / ("." + abs.filename().string() + "." + tag + "-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw IoError(target.string() + ": cannot create a temporary folder beside it");
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(tmpl.c_str(), 0777 & ~mask);
  return tmpl;
}

}  // namespace spherecal
