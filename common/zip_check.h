// Integrity check of a zip archive (a torch::serialize checkpoint is one): every entry is read to
// its end and its CRC-32 compared with the one the archive stores. libtorch's own reader skips
// that check, so a flipped byte in a weight tensor would otherwise load silently.
#pragma once

#include <string>

namespace mtp {

// InputError naming `what` (e.g. "checkpoint 'x.ckpt'") and the first bad entry when the file is
// not a zip archive, is truncated, or an entry's data does not match its CRC-32.
void VerifyZipArchive(const std::string& path, const std::string& what);

}  // namespace mtp
