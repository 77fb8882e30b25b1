// MPI ranks for sharded builds (cli/cluster.hpp).
#include "cli/cluster.hpp"

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#ifdef THEATERGEN_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only: no deprecated C++ bindings to link
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace tg {

namespace {

// Inside a job started by mpirun / srun (OpenMPI, PMI, PMIx set these).
bool inMpiJob() { return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK"); }

}  // namespace

Cluster::Cluster([[maybe_unused]] int& argc, [[maybe_unused]] char**& argv) {
#ifdef THEATERGEN_MPI
  if (!inMpiJob()) return;
  MPI_Init(&argc, &argv);
  self_.mpi = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &self_.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &self_.size);
#else
  (void)inMpiJob;
#endif
}

Cluster::~Cluster() {
#ifdef THEATERGEN_MPI
  if (self_.mpi) MPI_Finalize();
#endif
}

bool Cluster::allDone(bool ok) const {
#ifdef THEATERGEN_MPI
  if (self_.mpi) {
    // non-blocking, tested every 20 ms: a rank that finished first sleeps instead of spinning
    // on a core the others need (MPI implementations poll at full speed in blocking calls)
    int mine = ok ? 1 : 0, all = 0, done = 0;
    MPI_Request request;
    MPI_Iallreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD, &request);
    for (MPI_Test(&request, &done, MPI_STATUS_IGNORE); !done; MPI_Test(&request, &done, MPI_STATUS_IGNORE))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return all == 1;
  }
#endif
  return ok;
}

std::string clusterSupport() {
#ifdef THEATERGEN_MPI
  return "MPI " + std::to_string(MPI_VERSION) + "." + std::to_string(MPI_SUBVERSION);
#else
  return "no MPI (built without it: mpirun runs independent whole builds; use --shard)";
#endif
}

}  // namespace tg
