#include "common/progress.h"

#include <unistd.h>

#include <cstdio>

namespace mtp {

ProgressBar::ProgressBar(std::string label, long total)
    : label_(std::move(label)), total_(total), tty_(isatty(STDERR_FILENO) != 0) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

void ProgressBar::Update(long done, const std::string& status) {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100) && done < total_) return;
  last_draw_ = now;
  Draw(done, status);
}

void ProgressBar::Finish(const std::string& status) {
  Draw(total_, status);
  std::fputc('\n', stderr);
}

void ProgressBar::Draw(long done, const std::string& status) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double left = done > 0 ? elapsed * (total_ - done) / done : 0.0;
  const int width = 30;
  const int filled = total_ > 0 ? static_cast<int>(width * done / total_) : width;
  std::string bar(filled, '#');
  bar.resize(width, '.');
  // Without a terminal, print a plain line at most every 10% so logs stay readable.
  if (!tty_) {
    const long decile = total_ > 0 ? 10 * done / total_ : 10;
    if (decile == last_decile_ && done < total_) return;
    last_decile_ = decile;
  }
  std::fprintf(stderr, "%s%s [%s] %ld/%ld %s | %.0fs elapsed, %.0fs left%s", tty_ ? "\r" : "",
               label_.c_str(), bar.c_str(), done, total_, status.c_str(), elapsed, left,
               tty_ ? "\033[K" : "\n");
  std::fflush(stderr);
}

}  // namespace mtp
