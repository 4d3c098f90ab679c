// A one-line terminal progress bar on stderr: done/total, a caller-given status text and the
// estimated time left. Silent when stderr is not a terminal.
#pragma once

#include <chrono>
#include <string>

namespace mtp {

class ProgressBar {
 public:
  ProgressBar(std::string label, long total);
  // Updates the bar to `done` items with `status` (e.g. "success 48/50"). Rate-limited to 10 Hz.
  void Update(long done, const std::string& status = "");
  // Draws the final state and a newline.
  void Finish(const std::string& status = "");

 private:
  void Draw(long done, const std::string& status);
  std::string label_;
  long total_;
  bool tty_;
  long last_decile_ = -1;  // without a terminal: the tenth of the work last printed
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace mtp
