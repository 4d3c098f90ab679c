// The few MPI calls a multi-process suite needs, behind one class so that the scheduler
// (bench/eval/suite.cc) has no MPI types and the build works without MPI (MTP_HAVE_MPI unset:
// LaunchedUnderMpi() is false and MpiSession cannot be made). All calls must come from the
// thread that made the session (MPI_THREAD_FUNNELED).
#pragma once

#include <string>

namespace mtp::eval {

// True when this build has MPI and the process was started by an MPI launcher (mpirun, srun):
// the launchers' environment variables are present. A plain `mtpbench suite` never touches MPI.
bool LaunchedUnderMpi();

// Message tags between rank 0 (the scheduler) and the others.
enum MpiTag : int {
  kTagJob = 1,   // rank 0 -> r: run job `value`
  kTagStop = 2,  // rank 0 -> r: exit with code `value` (0: all done)
  kTagDone = 3,  // r -> rank 0: job `value` finished
  kTagFail = 4,  // r -> rank 0: job `value` failed; text = "<exit code> <message>"
};

struct MpiMessage {
  int source = -1, tag = 0, value = 0;
  std::string text;
};

class MpiSession {
 public:
  // MPI_Init_thread with MPI_THREAD_FUNNELED (SystemError if the library offers less).
  MpiSession();
  // MPI_Finalize if Finalize() was not called.
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  // Sends a small message (blocking; small messages complete without a matching receive).
  void Send(int dest, int tag, int value, const std::string& text = "");
  // Receives one pending message if there is one (MPI_Iprobe; never blocks).
  bool Poll(MpiMessage* m);
  // The maximum of `value` over all ranks (collective).
  int AllMax(int value);
  void Finalize();

 private:
  int rank_ = 0, size_ = 1;
  bool finalized_ = false;
};

}  // namespace mtp::eval
