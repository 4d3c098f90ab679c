// File-system rules every writer follows: where an atomic write puts its temporary, how a
// killed write's temporary is cleaned up, and checking an output path before any work starts.
#pragma once

#include <string>

namespace mtp {

// The temporary next to `path` that an atomic write fills before it renames it onto `path`:
// "<dir>/.<name>.tmp-<pid>" (hidden, and named after the writing process).
std::string TempPathFor(const std::string& path);

// Removes the temporaries of `path` (TempPathFor of any process) whose process no longer runs:
// what a killed or failed write left. Returns how many were removed.
int RemoveStaleTemps(const std::string& path);

// InputError naming `what` (e.g. "--out 'x.json'") unless a file can be written at `path`: it
// must not be a folder, and its nearest existing ancestor must be a writable folder (missing
// folders below it are created by the writer). Checked before work whose result goes there.
void CheckOutputFile(const std::string& path, const std::string& what);

// The same for an output folder: a folder, or creatable under a writable one.
void CheckOutputFolder(const std::string& path, const std::string& what);

// An advisory lock (flock(2)) on "<dir>/.lock", held for the object's life; the file holds the
// holder's PID. The kernel drops the lock when its process dies, so the lock file a killed run
// left is simply taken over.
class FolderLock {
 public:
  // Creates `dir` if needed. InputError naming `what` and the holder's PID when another process
  // holds the lock; SystemError when the lock file cannot be created.
  FolderLock(const std::string& dir, const std::string& what);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace mtp
