#include "bench/eval/mpi_comm.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/error.h"

#ifdef MTP_HAVE_MPI
#include <mpi.h>
#endif

namespace mtp::eval {

bool LaunchedUnderMpi() {
#ifdef MTP_HAVE_MPI
  // OpenMPI's mpirun, PMIx (srun --mpi=pmix, OpenMPI 5), PMI-1/2 (srun, MPICH's hydra).
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(v) != nullptr) return true;
#endif
  return false;
}

#ifdef MTP_HAVE_MPI

MpiSession::MpiSession() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw SystemError("the MPI library does not support MPI_THREAD_FUNNELED");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() { Finalize(); }

void MpiSession::Finalize() {
  if (finalized_) return;
  finalized_ = true;
  MPI_Finalize();
}

void MpiSession::Send(int dest, int tag, int value, const std::string& text) {
  // One buffer: the int, then the text's bytes.
  std::vector<char> buf(sizeof(int) + text.size());
  std::memcpy(buf.data(), &value, sizeof(int));
  std::memcpy(buf.data() + sizeof(int), text.data(), text.size());
  MPI_Send(buf.data(), static_cast<int>(buf.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}

bool MpiSession::Poll(MpiMessage* m) {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
  if (!flag) return false;
  int count = 0;
  MPI_Get_count(&st, MPI_CHAR, &count);
  std::vector<char> buf(std::max<int>(count, sizeof(int)));
  MPI_Recv(buf.data(), count, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
           MPI_STATUS_IGNORE);
  m->source = st.MPI_SOURCE;
  m->tag = st.MPI_TAG;
  std::memcpy(&m->value, buf.data(), sizeof(int));
  m->text.assign(buf.data() + sizeof(int), buf.data() + std::max<int>(count, sizeof(int)));
  return true;
}

int MpiSession::AllMax(int value) {
  int out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return out;
}

#else  // !MTP_HAVE_MPI

MpiSession::MpiSession() { throw SystemError("mtpbench was built without MPI"); }
MpiSession::~MpiSession() = default;
void MpiSession::Finalize() {}
void MpiSession::Send(int, int, int, const std::string&) {}
bool MpiSession::Poll(MpiMessage*) { return false; }
int MpiSession::AllMax(int value) { return value; }

#endif

}  // namespace mtp::eval
