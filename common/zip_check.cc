#include "common/zip_check.h"

#include <unzip.h>

#include <memory>
#include <vector>

#include "common/error.h"

namespace mtp {

void VerifyZipArchive(const std::string& path, const std::string& what) {
  std::unique_ptr<void, int (*)(unzFile)> zip(unzOpen64(path.c_str()), unzClose);
  if (!zip) throw InputError(Msg(what, " is not a readable zip archive (truncated or corrupt)"));
  std::vector<char> buffer(1 << 20);
  char name[512];
  int rc = unzGoToFirstFile(zip.get());
  while (rc == UNZ_OK) {
    unz_file_info64 info;
    if (unzGetCurrentFileInfo64(zip.get(), &info, name, sizeof(name), nullptr, 0, nullptr, 0) !=
            UNZ_OK ||
        unzOpenCurrentFile(zip.get()) != UNZ_OK)
      throw InputError(Msg(what, " is corrupt: an entry's header cannot be read"));
    int got = 0;
    while ((got = unzReadCurrentFile(zip.get(), buffer.data(),
                                     static_cast<unsigned>(buffer.size()))) > 0) {
    }
    const int closed = unzCloseCurrentFile(zip.get());
    if (got < 0 || closed == UNZ_CRCERROR)
      throw InputError(Msg(what, " is corrupt: entry '", name,
                           got < 0 ? "' cannot be read to its end" : "' fails its CRC-32 check"));
    rc = unzGoToNextFile(zip.get());
  }
  if (rc != UNZ_END_OF_LIST_OF_FILE)
    throw InputError(Msg(what, " is corrupt: its list of entries cannot be read"));
}

}  // namespace mtp
